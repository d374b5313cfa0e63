"""Comfort weighting filters against the standard's table and the seed's polynomial."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from regenopt.errors import ParameterError
from regenopt.weighting import comfort_filter

#: ISO 2631-1:1997 Table 3 (copied from shared/reference/ with its notes)
TABLE = Path(__file__).resolve().parent / "data" / "iso2631-1-wk-table.csv"


def _table():
    data = np.loadtxt(TABLE, delimiter=",", comments="#", skiprows=5)
    # evaluate at the exact one-third-octave centres 10^(k/10) Hz, as the table notes say
    exact = 10 ** (np.round(10 * np.log10(data[:, 0])) / 10)
    return exact, data[:, 1] / 1000.0


def test_iso2631_wk_matches_table3():
    f, wk = _table()
    gain = np.abs(comfort_filter("iso2631").frequency_response(f))
    rel = np.abs(gain / wk - 1)
    # tolerances stated with the table: "about 2.5 %" overall (largest here 2.52 %, at 160 Hz),
    # 1 % from 0.2 Hz to 63 Hz (largest here 0.82 %)
    assert rel.max() < 0.026
    band = (f > 0.19) & (f < 64)
    assert rel[band].max() < 0.01


def test_iso2631_is_eighth_order_strictly_proper_and_stable():
    wk = comfort_filter("iso2631")
    assert wk.order == 8
    assert wk.D[0, 0] == 0.0
    assert np.max(np.linalg.eigvals(wk.A).real) < 0


def test_zuo_nayfeh_matches_seed_eq7():
    f = np.logspace(-2, 3, 60)
    s = 2j * np.pi * f
    seed = (80.03 * s**2 + 989 * s + 0.02108) / (s**3 + 78.92 * s**2 + 2412 * s + 5614)
    got = comfort_filter("zuo-nayfeh").frequency_response(f)
    assert np.max(np.abs(got - seed) / np.abs(seed)) < 1e-12


def test_unknown_weighting():
    with pytest.raises(ParameterError, match=r"weighting must be one of iso2631, zuo-nayfeh; got 'wk'"):
        comfort_filter("wk")


@pytest.mark.parametrize("name", ["iso2631", "zuo-nayfeh"])
def test_cached_filter_is_read_only(name):
    """The cache hands out one object: an in-place change must raise, not alter later results."""
    wk = comfort_filter(name)
    before = wk.C.copy()
    for key in ("A", "B", "C", "D"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(wk, key)[...] *= 2.0
    with pytest.raises(ValueError, match="read-only"):
        wk.C *= 2.0
    assert comfort_filter(name) is wk
    np.testing.assert_array_equal(comfort_filter(name).C, before)


def test_filter_copies_its_inputs():
    from regenopt.weighting import StateSpaceFilter

    A = np.array([[-1.0]])
    f = StateSpaceFilter(A=A, B=np.ones((1, 1)), C=np.ones((1, 1)), D=np.zeros((1, 1)),
                         name="lag")
    A[0, 0] = 5.0  # the caller's array stays writable and the filter does not see the change
    assert f.A[0, 0] == -1.0 and not f.A.flags.writeable


@pytest.mark.parametrize("key, bad, message", [
    ("B", np.ones((2, 1)), r"B must have shape \(1, 1\).*got \(2, 1\)"),
    ("C", np.ones((1, 2)), r"C must have shape \(1, 1\).*got \(1, 2\)"),
    ("D", np.zeros((1, 2)), r"D must have shape \(1, 1\).*got \(1, 2\)"),
    ("A", np.ones((1, 2)), r"A must have shape \(1, 1\).*got \(1, 2\)"),
    ("B", np.ones(1), r"B must be a 2-D array; got shape \(1,\)"),
    ("A", np.array([[np.nan]]), "A has non-finite entries"),
])
def test_filter_shapes_checked_at_construction(key, bad, message):
    from regenopt.weighting import StateSpaceFilter

    parts = dict(A=np.array([[-1.0]]), B=np.ones((1, 1)), C=np.ones((1, 1)),
                 D=np.zeros((1, 1)))
    parts[key] = bad
    with pytest.raises(ParameterError, match=message):
        StateSpaceFilter(**parts, name="lag")
