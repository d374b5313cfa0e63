"""``python -m studies.full_car`` and its coherence fit (the full-car numbers of
docs/theory.md §11). References: the half car (correlated tracks and a symmetric car are two
half cars, docs/theory.md §11), the closed form of the half car's wheelbase term (§8, written
out here with scipy's expm), :func:`regenopt.evaluate` for the table's cells, frequency-domain
quadrature for the coherence section, an independent minimax fit for the coherence constants,
and the docs' tables, whose numbers must be the ones the study prints."""

from __future__ import annotations

import contextlib
import io
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
import scipy.special

import regenopt as ro
from regenopt.tracks import ISOTROPIC_FIT_ERROR, ISOTROPIC_XC
from tests.test_study_half_car import _table_numbers  # the docs-table reader
from studies.full_car import (CUTOFF, R_E, coherence_effect, coherence_fit, main, power_rows,
                              split_by_source)

ROOT = Path(__file__).resolve().parents[1]
ROAD = ro.Road.iso8608_class("C")


@pytest.fixture(scope="module")
def rows():
    return power_rows((30.0, 60.0))


# --- the coherence fit -------------------------------------------------------------------

def test_fit_constants_of_the_library_are_the_recomputed_ones_to_their_digits():
    result = coherence_fit.fit()
    assert f"{result.x_c:.4f}" == f"{ISOTROPIC_XC:.4f}"
    assert f"{result.max_error:.3f}" == f"{ISOTROPIC_FIT_ERROR:.3f}"
    # a second method: the equioscillation of the minimax solved as a root in x_c (the error
    # at its negative peak equals the one at its positive peak), on a grid of its own
    x = np.logspace(-3, 2, 50001)
    g = x * scipy.special.k1(x)

    def unbalance(xc):
        e = 1.0 / (1.0 + (x / xc) ** 2) - g
        return e.max() + e.min()

    xc = scipy.optimize.brentq(unbalance, 1.0, 1.4, xtol=1e-12)
    assert result.x_c == pytest.approx(xc, abs=2e-6)
    err = np.abs(1.0 / (1.0 + (x / ISOTROPIC_XC) ** 2) - g).max()
    assert err <= ISOTROPIC_FIT_ERROR            # the stated error bounds the rounded x_c's
    # the two largest peaks have opposite signs and equal size (a minimax)
    big = sorted(result.peaks, key=lambda p: -abs(p[1]))[:2]
    assert big[0][1] * big[1][1] < 0
    assert abs(big[0][1]) == pytest.approx(abs(big[1][1]), rel=1e-4)


def test_fit_figure_and_its_file(tmp_path):
    fig = coherence_fit.figure(coherence_fit.fit())
    assert len(fig.axes) == 2
    line = fig.axes[0].get_lines()[0]
    xs, ys = line.get_data()
    k = np.searchsorted(xs, 1.0)
    assert ys[k] == pytest.approx(xs[k] * scipy.special.k1(xs[k]), rel=1e-12)  # x K1(x)
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert coherence_fit.main(["--out", str(tmp_path)]) == 0
    assert (tmp_path / "coherence_fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [tmp_path / "coherence_fit.png"]   # no temporary left
    assert "printed digits: x_c = 1.1825, max error = 0.033" in buffer.getvalue()


# --- the power table ---------------------------------------------------------------------

def test_correlated_tracks_give_twice_the_half_car(rows):
    for r in rows:
        assert r.correlated == pytest.approx(r.half2, rel=1e-10)
        assert r.correlated_cutoff == pytest.approx(r.half2_cutoff, rel=1e-10)


def test_table_cells_are_what_evaluate_gives(rows):
    full, quarter = ro.get_vehicle("zuo2013-full-car"), ro.get_vehicle("zuo2013-midsize")
    tr = ro.get_transducer("ref-ballscrew").with_load(R_E)
    r = next(r for r in rows if r.speed_mph == 60.0 and r.index == "power_electrical_W")
    v = ro.mph(60.0)
    corners = {c: tr for c in full.corner_names}
    assert r.isotropic == ro.evaluate(full, corners, ROAD, v).power_electrical_W
    ind = replace(full, road_tracks="independent")
    assert r.independent == ro.evaluate(ind, corners, replace(ROAD, cutoff=CUTOFF),
                                        v).power_electrical_W
    assert r.quarter4 == 4 * ro.evaluate(quarter, tr, ROAD, v).power_electrical_W
    # passive: four quarter cars are Karnopp's 4 k1 q/2 exactly (docs/theory.md §3)
    p = next(r for r in rows if r.speed_mph == 30.0 and r.index == "power_mechanical_W")
    assert p.quarter4 == pytest.approx(4 * quarter.k1 * ROAD.intensity(ro.mph(30.0)) / 2,
                                       rel=1e-10)


def test_wheelbase_step_is_the_half_cars_closed_form(rows):
    """2 P_half - 4 P_quarter = -2 q k1r z1r(τ), z1r(τ) = [e^{Aτ} B_f]_{rear tyre deflection}
    (docs/theory.md §8), from the half car's own matrices."""
    half = ro.get_vehicle("zuo2013-half-car")
    for r in rows:
        if r.index != "power_mechanical_W":
            continue
        sys = ro.build_model(half, ro.ViscousDamper(c=1388.0), ROAD, ro.mph(r.speed_mph),
                             weighting=None)
        g = scipy.linalg.expm(np.asarray(sys.A) * sys.noise.delays[1]) \
            @ np.asarray(sys.B)[:, sys.noise_columns[0]]
        term = -float(sys.q) * half.rear.k1 * g[sys.states.index("rear.tyre_deflection")]
        assert r.half2 - r.quarter4 == pytest.approx(2 * term, rel=1e-8)
        assert 1e-4 < (r.half2 - r.quarter4) / r.quarter4 < 1e-2


def test_isotropic_power_splits_into_its_common_and_difference_tracks(rows):
    for r in rows:
        assert r.common + r.difference == pytest.approx(r.isotropic, rel=1e-10)
        assert r.common_no_delay + r.difference_no_delay > r.half2_no_delay  # coloured split
    # the split of any mean square too, and the difference track alone excites no pitch
    car = ro.get_vehicle("zuo2013-full-car")
    sys = ro.build_model(car, {c: ro.ViscousDamper(c=1388.0) for c in car.corner_names}, ROAD,
                         ro.mph(60.0))
    common, difference = split_by_source(sys)
    whole = ro.indices_from_covariance(sys, ro.covariance(sys))
    assert (common["roll_accel_rms_rad_s2"] ** 2 + difference["roll_accel_rms_rad_s2"] ** 2
            == pytest.approx(whole["roll_accel_rms_rad_s2"] ** 2, rel=1e-10))
    assert common["roll_accel_rms_rad_s2"] <= 1e-6 * whole["roll_accel_rms_rad_s2"]
    assert difference["pitch_accel_rms_rad_s2"] <= 1e-6 * whole["pitch_accel_rms_rad_s2"]


def test_coherence_effect_quadrature_checks_lyapunov_and_stays_within_its_bound():
    for e in coherence_effect(60.0):
        assert e["rho"] == pytest.approx(e["lyapunov"], rel=1e-6), e["index"]
        ms = (lambda z: z * z) if e["rms"] else (lambda z: z)
        assert abs(ms(e["gamma"]) - ms(e["rho"])) <= e["ms_bound"], e["index"]
        assert e["gamma"] != pytest.approx(e["rho"], rel=1e-6)  # the fit error is visible


# --- the study's output and the docs ---------------------------------------------------

@pytest.fixture(scope="module")
def output():
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main([]) == 0
    return buffer.getvalue()


@pytest.mark.slow
def test_docs_full_car_tables_are_the_study_output(output):
    theory = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    section = theory[theory.index("## 11. The full car"):]
    numbers = _table_numbers(section)
    assert len(numbers) > 80
    flat = output.replace("−", "-")
    inputs = {"30", "60", "90", "1", "0", "5"}
    missing = [n for n in numbers if n not in inputs and n.lstrip("+") not in flat
               and n not in flat]
    assert not missing, missing
    assert "python -m studies.full_car" in section


def test_main_refuses_a_bad_speed(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--speeds-mph", "-5"])
    assert exc.value.code == 2
    assert "--speeds-mph must be > 0 [mph]; got [-5.0]" in capsys.readouterr().err


def test_out_writes_the_table_and_the_figure(tmp_path):
    import json

    import pandas as pd

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(["--speeds-mph", "60", "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "power_table.csv")
    assert list(table["speed_mph"]) == [60.0, 60.0]
    row = table[table["index"] == "power_mechanical_W"].iloc[0]
    car = ro.get_vehicle("zuo2013-full-car")
    assert row["isotropic"] == ro.evaluate(car, ro.ViscousDamper(c=1388.0), ROAD,
                                           ro.mph(60.0)).power_mechanical_W
    side = json.loads((tmp_path / "power_table.json").read_text())
    assert side["rows"] == 2 and side["columns"] == list(table.columns)
    assert side["provenance"]["cutoff_rad_s"] == CUTOFF
    assert (tmp_path / "coherence_fit.png").read_bytes()[:4] == b"\x89PNG"
