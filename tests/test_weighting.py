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
