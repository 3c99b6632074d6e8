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
