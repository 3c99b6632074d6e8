# qftedu — the course's two commands: `make lab` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.qftedu-installed
ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)

.PHONY: lab demo test fuzz bench html lite lite-serve install clean

$(STAMP): pyproject.toml
	@$(BIN)/python -m pip --version >/dev/null 2>&1 || $(PYTHON) -m venv --clear $(VENV)   # none yet, or a stub without pip
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[lab,test]'
	@mkdir -p $(VENV)/share/jupyter/lab/settings
	@printf '%s\n' '{"@jupyterlab/apputils-extension:notification": {"fetchNews": "false", "checkForUpdates": false}}' \
	    > $(VENV)/share/jupyter/lab/settings/overrides.json
	@touch $(STAMP)

install: $(STAMP)

## make lab: set up (first time) and open the course's index in JupyterLab
## (the kernels' websockets send each message at once: qftedu/websocket.py)
NODELAY = kernel_websocket_connection_class=qftedu.websocket.NoDelayConnection
lab: install
	$(BIN)/jupyter lab $(ROOT_FLAG) --ServerApp.$(NODELAY) index.ipynb

## make demo: the lecture demos (demos/) as Voila dashboards on this machine only
DEMO_PORT ?= 8866
demo: install
	@echo "Lecture demos: http://127.0.0.1:$(DEMO_PORT)/  (Ctrl-C stops the server)"
	@$(BIN)/voila demos --no-browser --port=$(DEMO_PORT) --Voila.ip=127.0.0.1 --Voila.$(NODELAY)

## make test: set up (first time), then the unit tests, every notebook executed from a fresh kernel,
## and the browser tests (tests/browser: skipped without /usr/bin/chromium unless QFTEDU_REQUIRE_BROWSER=1)
test: install
	@MPLBACKEND=Agg $(BIN)/python -m pytest --nbval-lax --nbval-current-env tests chapters exercises; \
	rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest collected no tests: a failure" >&2; exit 1; fi; exit $$rc

## make fuzz: the property tests alone (pytest -m property) at 10,000 examples each (FUZZ_EXAMPLES= to change),
## counting every failing example; prints a table of examples, failures and seconds per property.
## The properties run in parallel, one pytest-xdist worker a core (FUZZ_WORKERS= to change)
FUZZ_EXAMPLES ?= 10000
FUZZ_WORKERS ?= $(shell nproc 2>/dev/null || echo 2)
fuzz: install
	@MPLBACKEND=Agg QFTEDU_FUZZ=1 QFTEDU_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest -m property -q \
	    -n $(FUZZ_WORKERS) --dist worksteal tests

## make bench: the benchmarks (benchmarks/run.py): writes benchmarks/results.json and prints a table
bench: install
	@MPLBACKEND=Agg $(BIN)/python benchmarks/run.py $(BENCH)

## make html: the course as a static site in site/ (every chapter and the released exercises, executed)
html: install
	@MPLBACKEND=Agg $(BIN)/python tools/build_site.py --out site

## make lite: the course as a JupyterLite site in lite/ (tools/build_lite.py): JupyterLab and Python (Pyodide)
## in the reader's browser, nothing installed; make lite-serve builds it and serves it on 127.0.0.1:$(LITE_PORT)
LITE_PORT ?= 8000
lite: install
	@$(BIN)/python tools/build_lite.py --out lite

lite-serve: install
	@$(BIN)/python tools/build_lite.py --out lite --serve $(LITE_PORT)

clean:
	rm -rf $(VENV) .pytest_cache site lite
