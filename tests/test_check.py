import numpy as np

from qftedu import check


def test_tolerances_and_messages():
    assert check.db(3.05, 3.0, "GM", tol_db=0.1)
    r = check.db(3.5, 3.0, "GM", tol_db=0.1, hint="read it at −180°")
    assert not r and "0.1 dB" in r.message and "3.0" not in r.message.replace("0.1", "")
    assert "read it at −180°" in r.message
    assert check.degrees(359.8, -0.1, "phase", modulo_360=True)
    assert not check.degrees(359.8, -0.1, "phase")
    assert check.relative(101, 100, "k", rtol=0.02) and not check.relative(110, 100, "k", rtol=0.02)
    assert "sign" in check.relative(-100, 100, "k").message


def test_wrong_types_say_what_was_expected():
    for bad in ("3", None, True, [1, 2], np.nan):
        r = check.relative(bad, 1.0, "Mp")
        assert not r and "expected" in r.message
    assert check.relative(np.float64(1.0), 1.0, "Mp") and check.relative(np.array(1.0), 1.0, "Mp")
    items, bad = check.sequence([1, 2, 3], 2, "pair")
    assert items is None and "expected 2 values" in bad.message
    assert not check.boolean(1, True, "stable") and check.boolean(np.bool_(True), True, "stable")


def test_all_of():
    ok = check.all_of(check.integer(2, 2, "Z"), check.integer(1, 1, "P"))
    assert ok and "Z" in ok.message
    no = check.all_of(check.integer(2, 2, "Z"), check.integer(0, 1, "P"))
    assert not no and "P" in no.message and "Z" not in no.message
