"""Dominance filter, exact hypervolume, knee, nearest point and export of a Front."""

from __future__ import annotations

import csv
import itertools
import json

import numpy as np
import pytest

import regenopt as ro
from regenopt.optimize import Front, FrontPoint, hypervolume, nondominated_mask, simplex_grid


def _cells_oracle(P: np.ndarray, ref: int) -> int:
    """Independent oracle: count unit cells [c, c+1) (integer c) inside the dominated union
    of integer points P with reference ref (a cell is in the union iff some p <= c)."""
    m = P.shape[1]
    return sum(bool(np.any(np.all(P <= np.array(c), axis=1)))
               for c in itertools.product(range(ref), repeat=m))


@pytest.mark.parametrize("m", [2, 3])
def test_hypervolume_matches_cell_counting(m):
    rng = np.random.default_rng(7)
    for _ in range(5):
        P = rng.integers(0, 8, size=(12, m)).astype(float)
        assert hypervolume(P, [8.0] * m) == pytest.approx(_cells_oracle(P, 8), abs=1e-12)


def test_hypervolume_known_sets():
    # staircase 1x3, 2x2, 3x1 below (4, 4): 3 + 2 + 1 unit squares... of the union = 6
    assert hypervolume([[1, 3], [2, 2], [3, 1]], [4, 4]) == 6.0
    # points outside the reference box count for nothing; dominated points add nothing
    assert hypervolume([[5, 0], [1, 3], [2, 3.5]], [4, 4]) == 3.0
    # one point in 3-D: a box
    assert hypervolume([[0.5, 0.25, 0.0]], [1.0, 1.0, 2.0]) == pytest.approx(0.75)
    with pytest.raises(ro.ParameterError, match="1 to 3 objectives; got 4"):
        hypervolume(np.zeros((2, 4)), np.ones(4))
    with pytest.raises(ro.ParameterError, match="reference must have 2 values; got 3"):
        hypervolume([[0, 0]], [1, 1, 1])


def test_nondominated_mask_known_set():
    P = np.array([[1, 5], [2, 2], [3, 3], [5, 1], [2, 2], [1, 6]], dtype=float)
    # (3,3) is dominated by (2,2); (1,6) by (1,5); the duplicate (2,2) pair is kept
    assert nondominated_mask(P).tolist() == [True, True, False, True, True, False]


def test_simplex_grid():
    g = simplex_grid(3, 100)
    assert g.shape == (100, 3)
    assert np.allclose(g.sum(axis=1), 1.0) and np.all(g >= 0)
    for vertex in np.eye(3):
        assert np.any(np.all(np.isclose(g, vertex), axis=1))


def _point(design, objectives, label="nbi"):
    return FrontPoint(design=design, indices=dict(objectives), objectives=dict(objectives),
                      constraints={}, status="Solve_Succeeded", iterations=3, tradeoff={},
                      normal=[], constraint_multipliers={}, label=label)


def _front(rows):
    problem = {
        "name": "toy", "road": {"label": "ISO 8608 class C", "convention": "iso8608"},
        "road_intensity_q": 1e-3, "speed_m_s": 20.0, "weighting": "iso2631",
        "variables": [{"name": "R_e", "lower": 0.1, "upper": 10.0, "log": True, "unit": "Ohm"}],
        "objectives": [{"index": "comfort_weighted_rms_m_s2", "sense": "min"},
                       {"index": "power_electrical_W", "sense": "max"}],
        "hypervolume_reference": [2.0, 0.0],
    }
    pts = tuple(_point({"R_e": r}, {"comfort_weighted_rms_m_s2": c, "power_electrical_W": p})
                for r, c, p in rows)
    return Front(problem=problem, points=pts, method="nbi")


def test_front_filter_hypervolume_knee_nearest(tmp_path):
    rows = [(0.1, 1.0, 10.0), (1.0, 1.2, 60.0), (3.0, 1.5, 80.0), (5.0, 1.6, 70.0),
            (9.0, 1.9, 82.0), (1.0, 1.2, 60.0)]
    front = _front(rows)
    nd = front.nondominated()
    # (1.6, 70) is dominated by (1.5, 80); the duplicate of (1.2, 60) is dropped
    assert [p.design["R_e"] for p in nd.points] == [0.1, 1.0, 3.0, 9.0]
    # maximised power: minimise -P with reference -0; staircase by hand:
    # (2-1.0)*10 + (2-1.2)*50 + (2-1.5)*20 + (2-1.9)*2 = 10 + 40 + 10 + 0.2
    assert nd.hypervolume() == pytest.approx(60.2)
    assert nd.knee().design["R_e"] == 1.0
    assert nd.nearest({"power_electrical_W": 79.0}).design["R_e"] == 3.0
    assert nd.nearest({"R_e": 8.0}).design["R_e"] == 9.0
    with pytest.raises(ro.ParameterError, match="target 'speed' is neither an objective"):
        nd.nearest({"speed": 1.0})
    nd.to_csv(tmp_path / "f.csv")
    nd.to_json(tmp_path / "f.json")
    lines = [l for l in (tmp_path / "f.csv").read_text().splitlines() if not l.startswith("#")]
    header = next(csv.reader([lines[0]]))
    assert header[0] == "R_e" and "power_electrical_W" in header and "status" in header
    assert len(lines) == 5
    data = json.loads((tmp_path / "f.json").read_text())
    assert data["road_intensity_q"] == 1e-3 and len(data["points"]) == 4
