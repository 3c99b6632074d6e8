"""Helpers for the wrong-answer tests of the exercises' self-checks (tests/test_exNN.py).

``rejects(check, *answer, hidden=(...))`` calls a check function with a plausible wrong answer and
asserts it fails with a message that contains none of the ``hidden`` values (the expected ones) in
any usual rounding; ``accepts(check, *answer)`` asserts a right answer passes. tests/test_check.py
asserts that every function in an exercise module's ``QUESTIONS`` is fed at least three wrong
answers through ``rejects`` in its test file.
"""
import numbers

import numpy as np


def _renderings(v):
    if isinstance(v, str):
        return {v}
    if isinstance(v, numbers.Integral) and not isinstance(v, bool):
        return set() if abs(v) < 10 else {str(v)}      # small counts appear in any message
    v = float(v)
    out = {f"{v:.{d}f}" for d in (2, 3, 4)} | {f"{v:.3g}", f"{v:.4g}", f"{v:g}", repr(v)}
    return {r for r in out if len(r.strip("-0.")) >= 2}  # '0.00', '1' are not revealing


def hides(result, *hidden):
    """Assert that the message of ``result`` shows none of the values ``hidden``."""
    for v in hidden:
        for text in _renderings(v):
            assert text not in result.message, f"the message reveals {v!r} as {text!r}: {result.message}"


def rejects(check, *answer, hidden=(), says=None, **kw):
    """Assert that ``check(*answer, **kw)`` fails, reveals none of ``hidden`` and (if ``says`` is given)
    contains that text; returns the result."""
    result = check(*answer, **kw)
    assert not result, f"{check.__module__}.{check.__name__} accepted a wrong answer {answer!r}: {result.message}"
    assert result.message.startswith("✘"), result.message
    hides(result, *hidden)
    if says is not None:
        assert says in result.message, f"expected {says!r} in: {result.message}"
    return result


def accepts(check, *answer, **kw):
    """Assert that ``check(*answer, **kw)`` passes; returns the result."""
    result = check(*answer, **kw)
    assert result, f"{check.__module__}.{check.__name__} rejected a right answer {answer!r}: {result.message}"
    return result


def tolerance_edges(check, args, i, tol, kind):
    """The window of answer ``i`` of ``check`` is where its docstring says: the right answers
    ``args`` moved by 0.8 of the tolerance ``tol`` (a fraction for ``kind`` "rel", in the answer's
    unit for "abs") pass on either side, moved by 1.2 of it they fail."""
    for factor, ok in ((0.8, True), (-0.8, True), (1.2, False), (-1.2, False)):
        a = list(args)
        a[i] = a[i] * (1 + factor * tol) if kind == "rel" else a[i] + factor * tol
        if ok:
            accepts(check, *a)
        else:
            rejects(check, *a, hidden=args)
