import os

import matplotlib

matplotlib.use("Agg")

import control  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def s():
    return control.tf("s")


def closed_loop_rhp(L):
    """Independent truth: right-half-plane roots of D + N, and the smallest |Re| among all roots."""
    num, den = L.num[0][0], L.den[0][0]
    r = np.roots(np.polyadd(num, den))
    return int(np.sum(r.real > 0)), float(np.min(np.abs(r.real))) if r.size else np.inf


@pytest.fixture(autouse=True)
def _close_figures():
    """Widgets and plots open figures; close them after every test."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


# ----------------------------------------------------------------------------------------------
# property tests (Hypothesis): a CI profile of a few hundred examples a property, and `make fuzz`
# (QFTEDU_FUZZ=1) with at least 10,000, which counts every failing example instead of stopping at
# the first and prints the counts at the end (see tests/properties.py).

from hypothesis import HealthCheck, settings  # noqa: E402

from properties import FUZZ, fuzz_collect, fuzz_counts, fuzz_record, fuzz_report  # noqa: E402

_QUIET = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]
settings.register_profile(
    "ci", max_examples=int(os.environ.get("QFTEDU_EXAMPLES", "200")), deadline=None, derandomize=True,
    database=None, suppress_health_check=_QUIET, print_blob=True)
settings.register_profile(
    "fuzz", max_examples=int(os.environ.get("QFTEDU_EXAMPLES", "10000")), deadline=None, database=None,
    suppress_health_check=_QUIET, print_blob=True)
settings.load_profile("fuzz" if FUZZ else "ci")


def pytest_runtest_logreport(report):
    for key, record in getattr(report, "user_properties", ()):
        if key == "qftedu_fuzz":
            fuzz_collect(record)


def pytest_terminal_summary(terminalreporter):
    if FUZZ:
        terminalreporter.write_line(fuzz_report())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In fuzz mode a property whose examples failed (counted, not raised) is reported failed, and
    every property's report carries its counts (to the table, from whichever process ran it)."""
    outcome = yield
    report = outcome.get_result()
    fn = getattr(item, "function", None)
    if FUZZ and call.when == "call" and fn is not None and fuzz_counts(fn.__name__):
        report.user_properties.append(("qftedu_fuzz", fuzz_record(fn.__name__)))
        c = fuzz_counts(fn.__name__)
        if report.passed and c["failures"]:
            report.outcome = "failed"
            report.longrepr = (f"{c['failures']} of {c['examples']} examples failed, e.g.\n"
                               + "\n".join(c["first"]))
