"""Shared machinery of the property tests (Hypothesis): the fuzz switch and failure counting.

Under ``make test`` (the "ci" profile in conftest.py) a property runs a few hundred examples,
derandomised, and fails at its first counter-example as usual. Under ``make fuzz``
(``QFTEDU_FUZZ=1``, the "fuzz" profile: 10,000 examples a property, random) a property decorated
with :func:`counted` records every failing example instead of stopping, so the run reports how
many of the examples failed; the session fails if any did.
"""
from __future__ import annotations

import functools
import os
import time

from hypothesis.errors import HypothesisException, UnsatisfiedAssumption

FUZZ = os.environ.get("QFTEDU_FUZZ") == "1"
_COUNTS: dict = {}


def examples(ci: int) -> int:
    """Examples for a costly property: ``ci`` under ``make test``, the fuzz profile's count under
    ``make fuzz`` (use as ``@settings(max_examples=examples(50))``)."""
    return int(os.environ.get("QFTEDU_EXAMPLES", "10000")) if FUZZ else ci


def _shown(v):
    """An argument as a failure report shows it: a drawn object by its recipe, arrays in full precision
    (``tolist``), so that the example can be built again."""
    if getattr(v, "recipe", None):
        return v.recipe
    if hasattr(v, "tolist") and hasattr(v, "dtype"):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return type(v)(_shown(x) for x in v)
    return v


def counted(test):
    """Put under ``@given``: counts the examples and, in fuzz mode, the failing ones (keeping the
    first three with their arguments) without stopping the run."""
    name = test.__name__

    @functools.wraps(test)
    def run(*args, **kwargs):
        c = _COUNTS.setdefault(name, {"examples": 0, "failures": 0, "first": [], "seconds": 0.0})
        t0 = time.perf_counter()
        try:
            test(*args, **kwargs)
        except (UnsatisfiedAssumption, HypothesisException):
            raise
        except Exception as e:  # noqa: BLE001 - in fuzz mode every failure is counted
            c["examples"] += 1
            if not FUZZ:
                raise
            c["failures"] += 1
            if len(c["first"]) < 3:
                shown = {k: _shown(v) for k, v in kwargs.items()}
                c["first"].append(f"{type(e).__name__}: {str(e)[:300]} | args={args!r:.300} kwargs={shown!r:.2000}")
        else:
            c["examples"] += 1
        finally:
            c["seconds"] += time.perf_counter() - t0

    return run


def fuzz_counts(name: str):
    """The counts of the property named ``name`` (None if it has not run)."""
    return _COUNTS.get(name)


def fuzz_record(name: str) -> dict:
    """What a test report carries of the property named ``name``: this process's counts so far, with
    the process's name (a pytest-xdist worker's id, or "main"), for :func:`fuzz_collect`."""
    return {"worker": os.environ.get("PYTEST_XDIST_WORKER", "main"), "name": name,
            "counts": dict(_COUNTS.get(name, {}))}


_REPORTED: dict = {}   # (worker, property) -> that worker's counts so far, as its last report carried


def fuzz_collect(record: dict) -> None:
    """Keeps a report's :func:`fuzz_record` (in the process that prints the table: with pytest-xdist
    the controller, which runs no test itself)."""
    if record["counts"]:
        _REPORTED[(record["worker"], record["name"])] = record["counts"]


def _merged() -> dict:
    """Every worker's counts, summed per property."""
    out: dict = {}
    for (_, name), c in sorted(_REPORTED.items()):
        m = out.setdefault(name, {"examples": 0, "failures": 0, "first": [], "seconds": 0.0})
        for k in ("examples", "failures", "seconds"):
            m[k] += c[k]
        m["first"] = (m["first"] + list(c["first"]))[:3]
    return out


def fuzz_report() -> str:
    """A table of the properties run (over every worker): examples, failures and time."""
    counts = _merged()
    lines = ["", "property fuzzing: examples, failing examples, seconds",
             f"{'property':58s} {'examples':>9s} {'failures':>9s} {'seconds':>9s}"]
    for name, c in sorted(counts.items()):
        lines.append(f"{name:58s} {c['examples']:9d} {c['failures']:9d} {c['seconds']:9.1f}")
        lines += [f"    e.g. {f}" for f in c["first"]]
    total = sum(c["examples"] for c in counts.values())
    lines.append(f"{'total':58s} {total:9d} {sum(c['failures'] for c in counts.values()):9d} "
                 f"{sum(c['seconds'] for c in counts.values()):9.1f}")
    return "\n".join(lines)
