"""Self-checks for the exercises: compare an answer with the truth, never reveal the truth.

Each exercise has a module here (``qftedu.check.ex02`` …) whose functions take a student's
answers, compute the expected values with the package, and return a :class:`Result`: truthy when
the answer passes, shown as a one-line message with a hint when it does not. Messages never
contain the expected value. Answers of the wrong type or shape get a message saying what was
expected, instead of an exception.

The comparison helpers below use tolerances suited to each kind of quantity: dB and degrees in
absolute terms (degrees modulo 360° where asked), other magnitudes relative to the expected value.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

__all__ = ["Result", "number", "db", "degrees", "relative", "integer", "boolean", "sequence", "array", "all_of"]


@dataclass(frozen=True)
class Result:
    """Outcome of a check: ``passed`` (bool) and a readable one-line ``message``."""

    passed: bool
    message: str

    def __bool__(self):
        return self.passed

    def __repr__(self):
        return self.message

    def _repr_html_(self):
        colour = "#1a7f37" if self.passed else "#b42318"
        return f'<span style="color:{colour};font-weight:600">{self.message}</span>'


def _ok(name):
    return Result(True, f"✔ {name}: correct.")


def _fail(name, why, hint=None):
    return Result(False, f"✘ {name}: {why}" + (f" Hint: {hint}" if hint else ""))


def number(answer, name: str):
    """(float, None) if ``answer`` is a finite real number, else (None, failing Result)."""
    if isinstance(answer, (bool, np.bool_)) or answer is None:
        return None, _fail(name, f"expected a number, got {type(answer).__name__}.")
    if isinstance(answer, np.ndarray) and answer.shape == ():
        answer = answer.item()
    if isinstance(answer, complex) and answer.imag == 0:
        answer = answer.real
    if not isinstance(answer, numbers.Real):
        return None, _fail(name, f"expected a real number, got {type(answer).__name__}.")
    x = float(answer)
    if not np.isfinite(x):
        return None, _fail(name, f"expected a finite number, got {x}.")
    return x, None


def _compare(answer, expected, name, allowed, what, hint, modulo=None):
    """Pass if |answer − expected| ≤ allowed (the error taken modulo ``modulo`` if given)."""
    x, bad = number(answer, name)
    if bad is not None:
        return bad
    err = x - expected
    if modulo:
        err = (err + modulo / 2) % modulo - modulo / 2
    if abs(err) <= allowed:
        return _ok(name)
    why = f"not within {what} of the expected value"
    if modulo is None and expected != 0 and np.sign(x) == -np.sign(expected):
        why += " (check the sign)"
    return _fail(name, why + ".", hint)


def db(answer, expected_db: float, name: str, tol_db: float = 0.1, hint=None) -> Result:
    """Check a value in dB to within ``tol_db`` dB."""
    return _compare(answer, expected_db, name, tol_db, f"{tol_db:g} dB", hint)


def degrees(answer, expected_deg: float, name: str, tol_deg: float = 0.5, hint=None,
            modulo_360: bool = False) -> Result:
    """Check an angle in degrees to within ``tol_deg`` (optionally modulo 360°)."""
    return _compare(answer, expected_deg, name, tol_deg, f"{tol_deg:g}°", hint,
                    modulo=360.0 if modulo_360 else None)


def relative(answer, expected: float, name: str, rtol: float = 0.01, hint=None) -> Result:
    """Check a magnitude, frequency or gain to within a relative tolerance ``rtol``."""
    return _compare(answer, expected, name, rtol * abs(expected), f"{100 * rtol:g}%", hint)


def integer(answer, expected: int, name: str, hint=None) -> Result:
    """Check a count (an integer, or a float equal to an integer or half-integer count)."""
    x, bad = number(answer, name)
    if bad is not None:
        return bad
    return _ok(name) if x == expected else _fail(name, "not the right count.", hint)


def boolean(answer, expected: bool, name: str, hint=None) -> Result:
    """Check a True/False answer."""
    if not isinstance(answer, (bool, np.bool_)):
        return _fail(name, f"expected True or False, got {type(answer).__name__}.")
    return _ok(name) if bool(answer) == expected else _fail(name, "that is not right.", hint)


def sequence(answer, n: int, name: str):
    """(list, None) if ``answer`` holds ``n`` items, else (None, failing Result)."""
    try:
        items = list(np.ravel(np.asarray(answer, dtype=object))) if not isinstance(answer, str) else None
    except Exception:  # pragma: no cover - exotic objects
        items = None
    if items is None or len(items) != n:
        got = "a string" if isinstance(answer, str) else (
            f"{len(items)} values" if items is not None else type(answer).__name__)
        return None, _fail(name, f"expected {n} values, got {got}.")
    return items, None


def array(answer, shape, name: str):
    """``(float array, None)`` if ``answer`` is a finite real array of ``shape``, else
    ``(None, failing Result)`` saying what was expected."""
    try:
        a = np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return None, _fail(name, f"expected a numeric array of shape {shape}, got {type(answer).__name__}.")
    if a.shape != shape:
        return None, _fail(name, f"expected shape {shape}, got {a.shape}.")
    if not np.all(np.isfinite(a)):
        return None, _fail(name, "expected finite numbers.")
    return a, None


def all_of(*results: Result) -> Result:
    """Combine several results into one: passes when all pass; lists the failures."""
    failed = [r.message for r in results if not r.passed]
    if not failed:
        return Result(True, "✔ " + "; ".join(r.message[2:].rstrip(".") for r in results) + ".")
    return Result(False, " ".join(failed))
