"""Tests of regenopt.resistance, its command and its study.

Reference values and where they come from:
- the L = 0 power optimum: the closed form R_e* = sqrt(R^2 + R M^2 k_e k_t/(c_p + c_0))
  (DESIGN.md; regenopt.analytic.optimal_load_resistance for k_e = k_t, c_0 = 0);
- constrained answers: a brute-force sweep of regenopt.h2.evaluate, 20 times denser than the
  selection's coarse sweep, written here independently of the selection code;
- mix expectations: weighted sums of direct evaluate() calls at the chosen R_e.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import regenopt as ro
import regenopt.io
from regenopt.analytic import optimal_load_resistance
from regenopt.cli import main as cli_main
from regenopt.errors import ParameterError
from regenopt.resistance import (
    LIMITS,
    Limits,
    OperatingCondition,
    OperatingMix,
    _Evaluator,
    analyse_resistance,
    closed_form_resistance,
    load_mix,
    power_optimal_resistance,
    schedule_resistance,
    select_for_mix,
    select_load_resistance,
)

from .conftest import execute_notebook
from .figure_data import capture_figures, line_starting

CAR = ro.get_vehicle("zuo2013-midsize")
REF = ro.TRANSDUCER_PRESETS["ref-ballscrew"]
ROAD_C, ROAD_D = ro.Road.iso8608_class("C"), ro.Road.iso8608_class("D")
V60, V80 = ro.mph(60), ro.mph(80)
ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- closed form (L = 0)

def _random_transducers(seed: int, n: int, general: bool) -> list[ro.Transducer]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        k_e = rng.uniform(0.04, 0.3)
        k_t = rng.uniform(0.04, 0.3) if general else k_e
        k_e, k_t = min(k_e, k_t), max(k_e, k_t)   # k_t < k_e (a machine creating power) is refused
        out.append(ro.Transducer.from_lead(
            lead=rng.uniform(0.005, 0.025), k_e=k_e, k_t=k_t, R=rng.uniform(0.2, 3.0), L=0.0,
            J=rng.uniform(0.0, 6e-5), c_p=rng.uniform(30.0, 500.0),
            c_0=rng.uniform(0.0, 400.0) if general else 0.0,
            allow_unequal_constants=general))   # general: k_e != k_t on purpose
    return out


@pytest.mark.parametrize("t", _random_transducers(seed=20261214, n=5, general=False))
def test_l0_optimum_matches_analytic_closed_form(t):
    road = ro.Road.iso8608(float(np.random.default_rng(1).uniform(2e-5, 1e-3)))
    choice = power_optimal_resistance(CAR, t, road, ro.mph(45))
    expected = optimal_load_resistance(M=t.M, k_t=t.k_t, R=t.R, c_p=t.c_p)
    assert choice.load_resistance_ohm == pytest.approx(expected, rel=1e-6)
    assert choice.binding_constraint is None and choice.feasible
    # and the closed form really is a maximum of the exact model (independent check)
    p = [ro.evaluate(CAR, t.with_load(expected * f), road, ro.mph(45),
                     weighting=None).power_electrical_W for f in (0.99, 1.0, 1.01)]
    assert p[1] > p[0] and p[1] > p[2]


@pytest.mark.parametrize("t", _random_transducers(seed=7, n=3, general=True))
def test_l0_optimum_general_closed_form_with_c0_and_unequal_constants(t):
    choice = power_optimal_resistance(CAR, t, ROAD_D, ro.mph(70))
    r = math.sqrt(t.R**2 + t.R * t.M**2 * t.k_e * t.k_t / (t.c_p + t.c_0))
    assert choice.load_resistance_ohm == pytest.approx(r, rel=1e-6)
    assert closed_form_resistance(t) == pytest.approx(r, rel=1e-14)


def test_inductance_moves_the_optimum_and_matches_direct_maximisation():
    import scipy.optimize

    choice = power_optimal_resistance(CAR, REF, ROAD_C, V60)
    shift = choice.load_resistance_ohm / closed_form_resistance(REF) - 1.0
    assert 1e-4 < shift < 1e-2          # L = 2 mH: measurable, small
    # second method: Brent on the power itself from evaluate(), tight tolerance
    f = lambda u: -ro.evaluate(CAR, REF.with_load(math.exp(u)), ROAD_C, V60,  # noqa: E731
                               weighting=None).power_electrical_W
    res = scipy.optimize.minimize_scalar(f, bracket=(1.0, 1.3, 1.6), tol=1e-10)
    assert choice.load_resistance_ohm == pytest.approx(math.exp(res.x), rel=2e-5)
    assert choice.power_electrical_W == pytest.approx(-res.fun, rel=1e-10)


def test_optimum_is_independent_of_road_and_speed_without_cutoff():
    a = power_optimal_resistance(CAR, REF, ro.Road.iso8608_class("A"), ro.mph(30))
    b = power_optimal_resistance(CAR, REF, ROAD_D, V80)
    assert a.load_resistance_ohm == pytest.approx(b.load_resistance_ohm, rel=1e-6)


# --------------------------------------------------------------------------- constraints

def _brute(road, speed, n=1201, bounds=None):
    """Independent dense sweep of evaluate(): R_e and the indices the limits use."""
    lo, hi = bounds or (REF.R / 100, 100 * closed_form_resistance(REF))
    r = np.geomspace(lo, hi, n)
    rows = {name: [] for name in LIMITS}
    p_e = []
    for x in r:
        perf = ro.evaluate(CAR, REF.with_load(x), road, speed)
        p_e.append(perf.power_electrical_W)
        rows["comfort"].append(perf.comfort_weighted_rms_m_s2)
        rows["handling"].append(perf.handling_rms)
        rows["stroke_3sigma"].append(3 * perf.stroke_rms_m)
        rows["current_rms"].append(perf.current_rms_A)
        rows["voltage_rms"].append(perf.voltage_rms_V)
    return r, np.array(p_e), {k: np.array(v) for k, v in rows.items()}


@pytest.fixture(scope="module")
def brute_c60():
    return _brute(ROAD_C, V60)


CASES_C60 = [
    (Limits(max_stroke_3sigma=0.040), "stroke_3sigma"),
    (Limits(max_current_rms=4.0), "current_rms"),
    (Limits(max_voltage_rms=12.0), "voltage_rms"),
    (Limits(max_handling=0.24), "handling"),
    (Limits(max_comfort=1.05), "comfort"),
    (Limits(max_stroke_3sigma=0.060, max_current_rms=10.0, max_voltage_rms=40.0), None),
    (Limits(max_stroke_3sigma=0.045, max_current_rms=8.0, max_comfort=1.3), "stroke_3sigma"),
]


@pytest.mark.parametrize("limits,binding", CASES_C60)
def test_constrained_choice_against_brute_force(brute_c60, limits, binding):
    r, p_e, rows = brute_c60
    choice = select_load_resistance(CAR, REF, ROAD_C, V60, limits=limits)
    assert choice.feasible
    assert choice.binding_constraint == binding
    ok = np.ones_like(r, dtype=bool)
    for name, value in limits.active().items():
        ok &= rows[name] <= value
    assert ok.any()
    k = int(np.argmax(np.where(ok, p_e, -np.inf)))
    # never worse than the best feasible brute-force point, and no better than the free optimum
    assert choice.power_electrical_W >= p_e[k] * (1 - 1e-9)
    assert choice.power_electrical_W <= p_e.max() * (1 + 1e-6)
    # same place, to one brute-force step (ratio 1.0094) or better
    step = r[1] / r[0]
    assert abs(math.log(choice.load_resistance_ohm / r[k])) <= math.log(step)
    # the chosen design meets every limit (binding ones to rounding)
    for name, value, limit, _ in choice.limit_values:
        assert value <= limit * (1 + 1e-9), name
        if name == binding:
            assert value == pytest.approx(limit, rel=1e-9)


def test_feasible_band_edges_against_brute_force(brute_c60):
    r, _, rows = brute_c60
    limits = Limits(max_stroke_3sigma=0.060, max_current_rms=10.0)
    choice = select_load_resistance(CAR, REF, ROAD_C, V60, limits=limits)
    ok = (rows["stroke_3sigma"] <= 0.060) & (rows["current_rms"] <= 10.0)
    lo, hi = r[ok][0], r[ok][-1]
    ((a, b),) = choice.feasible_intervals
    step = r[1] / r[0]
    assert lo / step <= a <= lo and hi <= b <= hi * step


def test_comfort_limit_gives_two_sided_band_and_needs_weighting():
    # comfort is U-shaped in R_e: a limit above its minimum holds on an interval
    choice = select_load_resistance(CAR, REF, ROAD_C, V60, limits=Limits(max_comfort=1.05))
    ((a, b),) = choice.feasible_intervals
    assert 3.0 < a < b < 30.0
    with pytest.raises(ParameterError, match="comfort weighting"):
        select_load_resistance(CAR, REF, ROAD_C, V60, limits=Limits(max_comfort=1.0),
                               weighting=None)


# --------------------------------------------------------------------------- infeasible

def test_infeasible_pair_is_named():
    limits = Limits(max_stroke_3sigma=0.060, max_current_rms=20.0)
    choice = select_load_resistance(CAR, REF, ROAD_D, V80, limits=limits)
    assert not choice.feasible and choice.load_resistance_ohm is None
    assert choice.power_electrical_W is None and choice.performances == ()
    assert choice.conflicting_limits == (("stroke_3sigma", "current_rms"),)
    spans = dict(choice.limit_intervals)
    # each limit alone is feasible, on disjoint sides: stroke needs low R_e, current high
    assert spans["stroke_3sigma"][0][1] < spans["current_rms"][0][0]
    assert "stroke_3sigma + current_rms" in choice.summary()
    d = choice.as_dict()
    assert d["feasible"] is False and d["binding_constraint"] is None
    # brute force agrees: no sweep point meets both
    r, _, rows = _brute(ROAD_D, V80, n=301)
    assert not ((rows["stroke_3sigma"] <= 0.060) & (rows["current_rms"] <= 20.0)).any()


def test_single_impossible_limit_is_named_alone():
    limits = Limits(max_handling=0.5, max_stroke_3sigma=0.2)
    choice = select_load_resistance(CAR, REF, ROAD_D, V80, limits=limits, n_grid=31)
    assert choice.conflicting_limits == (("handling",),)
    (name, best, at), _ = choice.best_attainable
    assert name == "handling" and 0.5 < best < 0.53      # D at 80 mph: min RMS ~ 0.518


def test_bad_inputs_raise_parameter_errors():
    with pytest.raises(ParameterError, match="max_current_rms"):
        Limits(max_current_rms=-1.0)
    with pytest.raises(ParameterError, match="Transducer"):
        select_load_resistance(CAR, ro.ViscousDamper(c=1000.0), ROAD_C, V60)
    with pytest.raises(ParameterError, match="R_e_max must be > R_e_min"):
        select_load_resistance(CAR, REF, ROAD_C, V60, bounds=(5.0, 1.0))
    with pytest.raises(ParameterError, match="limits_in"):
        select_for_mix(CAR, REF, OperatingMix.single(ROAD_C, V60), limits_in="sometimes")
    with pytest.raises(ParameterError, match="n_grid"):
        select_load_resistance(CAR, REF, ROAD_C, V60, n_grid=2)


def test_range_end_is_reported():
    with pytest.warns(RuntimeWarning, match="widen bounds"):
        choice = select_load_resistance(CAR, REF, ROAD_C, V60, bounds=(0.1, 1.0), n_grid=11)
    assert choice.at_range_bound and choice.load_resistance_ohm == pytest.approx(1.0)


# --------------------------------------------------------------------------- mixes

def test_shares_time_and_distance():
    mix = OperatingMix.speed_histogram("C", [10.0, 20.0, 40.0], [1, 1, 2], share="distance")
    t = mix.time_shares()
    # time share ∝ distance share / speed: (1/10, 1/20, 2/40) normalised
    np.testing.assert_allclose(t, np.array([0.1, 0.05, 0.05]) / 0.2, rtol=1e-14)
    np.testing.assert_allclose(mix.distance_shares(), [0.25, 0.25, 0.5], rtol=1e-14)
    assert mix.mean_speed() == pytest.approx(1.0 / (0.25 / 10 + 0.25 / 20 + 0.5 / 40))
    grid = OperatingMix.grid(["A", "B"], [10.0, 20.0], road_weights=[3, 1],
                             speed_weights=[1, 1])
    np.testing.assert_allclose(grid.time_shares(), [0.375, 0.375, 0.125, 0.125])
    with pytest.raises(ParameterError, match="road_weights must have 2 entries"):
        OperatingMix.grid(["A", "B"], [10.0], road_weights=[1.0])
    with pytest.raises(ParameterError, match="must not all be zero"):
        OperatingMix.speed_histogram("C", [10.0], [0.0])


def test_q_scaling_of_the_evaluator_is_exact():
    ev = _Evaluator(CAR, REF, "iso2631")
    for cond in (OperatingCondition(road=ROAD_D, speed=V80),
                 OperatingCondition(road=ro.Road.zuo2013(16e-7), speed=ro.mph(33))):
        perf = ro.evaluate(CAR, REF.with_load(math.exp(0.7)), cond.road, cond.speed)
        for key in ("power_electrical_W", "power_mechanical_W", "comfort_weighted_rms_m_s2",
                    "handling_rms", "stroke_rms_m", "current_rms_A", "voltage_rms_V"):
            assert ev.value(0.7, cond, key) == pytest.approx(getattr(perf, key), rel=1e-9), key


@pytest.fixture(scope="module")
def mix_analysis():
    mix = OperatingMix.grid(["B", "D"], [ro.mph(40), ro.mph(80)], road_weights=[0.8, 0.2],
                            share="distance", name="test")
    limits = Limits(max_stroke_3sigma=0.080, max_current_rms=25.0)
    return mix, limits, analyse_resistance(CAR, REF, mix, limits=limits, n=61, n_grid=31)


def test_mix_expectation_is_weighted_sum_of_direct_evaluations(mix_analysis):
    mix, limits, analysis = mix_analysis
    fixed = analysis.choice
    assert fixed.feasible and fixed.binding_constraint == "stroke_3sigma"
    assert fixed.binding_condition == "ISO 8608 class D, 80 mph"
    perfs = [ro.evaluate(CAR, REF.with_load(fixed.load_resistance_ohm), c.road, c.speed)
             for c in mix.conditions]
    t = mix.time_shares()
    p = float(t @ [x.power_electrical_W for x in perfs])
    assert fixed.power_electrical_W == pytest.approx(p, rel=1e-12)
    assert fixed.energy_per_km_Wh == pytest.approx(p / mix.mean_speed() / 3.6, rel=1e-12)
    # the limit holds in every condition and binds in the worst
    assert max(3 * x.stroke_rms_m for x in perfs) == pytest.approx(0.080, rel=1e-9)
    # a single-condition selection at the worst condition gives the same R_e
    worst = select_load_resistance(CAR, REF, ROAD_D, V80, limits=limits, n_grid=31)
    assert fixed.load_resistance_ohm == pytest.approx(worst.load_resistance_ohm, rel=1e-9)


def test_schedule_gain(mix_analysis):
    mix, limits, analysis = mix_analysis
    sched = analysis.schedule
    t = mix.time_shares()
    per = [c.power_electrical_W for c in sched.per_condition]
    fixed = [p.power_electrical_W for p in sched.fixed.performances]
    assert sched.gain_W == pytest.approx(float(t @ (np.array(per) - np.array(fixed))),
                                         rel=1e-9)
    assert sched.gain_W > 0 and all(a >= b * (1 - 1e-9) for a, b in zip(per, fixed))
    # where no limit binds, the schedule uses the unconstrained optimum
    free = power_optimal_resistance(CAR, REF, ROAD_D, V80, n_grid=31).load_resistance_ohm
    rows = sched.table()[1]
    assert rows[0][6] == pytest.approx(free, rel=1e-6) and rows[0][9] == ""
    assert rows[3][9] == "stroke_3sigma"
    # the public function gives the same schedule
    again = schedule_resistance(CAR, REF, mix, limits=limits, n_grid=31)
    assert again.gain_W == pytest.approx(sched.gain_W, rel=1e-9)


def test_weights_change_expectation_not_fixed_choice(mix_analysis):
    mix, limits, analysis = mix_analysis
    other = OperatingMix(conditions=tuple(dataclasses.replace(c, weight=w) for c, w in
                                          zip(mix.conditions, (0.1, 0.1, 0.1, 0.7))),
                         share="time")
    choice = select_for_mix(CAR, REF, other, limits=limits, n_grid=31)
    # same shape of power in every condition (one cutoff): same maximiser, other expectation
    assert choice.load_resistance_ohm == pytest.approx(analysis.choice.load_resistance_ohm,
                                                       rel=1e-9)
    assert choice.power_electrical_W > 2 * analysis.choice.power_electrical_W


def test_limits_in_worst_checks_only_the_largest_intensity():
    mix = OperatingMix.grid(["B", "D"], [ro.mph(50)])
    limits = Limits(max_stroke_3sigma=0.08)
    every = select_for_mix(CAR, REF, mix, limits=limits, n_grid=31)
    worst = select_for_mix(CAR, REF, mix, limits=limits, limits_in="worst", n_grid=31)
    assert worst.limits_in == "worst"
    assert [c for *_, c in worst.limit_values] == ["ISO 8608 class D, 50 mph"]
    assert worst.load_resistance_ohm == pytest.approx(every.load_resistance_ohm, rel=1e-9)


def test_load_mix_forms_and_errors(tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text('[mix]\nshare = "distance"\nroads = ["A", "C"]\nroad_weights = [1, 3]\n'
                    'speeds_mph = [30, 60]\nspeed_weights = [1, 1]\n')
    mix = load_mix(grid)
    assert len(mix.conditions) == 4 and mix.share == "distance"
    assert mix.conditions[3].speed == pytest.approx(ro.mph(60))
    cond = tmp_path / "cond.toml"
    cond.write_text('[mix]\n[[mix.condition]]\nroad = "D"\nspeed_kmh = 100\nweight = 2\n'
                    'label = "rough"\n[[mix.condition]]\ngd = 2.56e-4\nspeed_m_s = 20\n')
    mix = load_mix(cond)
    assert mix.conditions[0].label == "rough" and mix.conditions[0].speed == pytest.approx(
        100 / 3.6)
    assert mix.conditions[1].road.coefficient == pytest.approx(2.56e-4)
    bad = tmp_path / "bad.toml"
    bad.write_text('[mix]\nroads = ["C"]\nspeeds_mph = [50]\nspeed_weight = [1]\n')
    with pytest.raises(ParameterError, match="unknown key 'speed_weight' in \\[mix\\]"):
        load_mix(bad)
    bad.write_text('[mix]\n[[mix.condition]]\nroad = "C"\nspeed_mph = 50\nwieght = 1\n')
    with pytest.raises(ParameterError, match="condition 1: unknown key 'wieght'"):
        load_mix(bad)
    bad.write_text('[mix]\n[[mix.condition]]\nroad = "C"\n')
    with pytest.raises(ParameterError, match="speed_mph"):
        load_mix(bad)
    bad.write_text('[road]\nx = 1\n')
    with pytest.raises(ParameterError, match="has no \\[mix\\] table"):
        load_mix(bad)


def test_choice_is_immutable_and_records_convention():
    choice = select_load_resistance(CAR, REF, ROAD_C, V60, n_grid=21)
    with pytest.raises(dataclasses.FrozenInstanceError):
        choice.load_resistance_ohm = 1.0  # type: ignore[misc]
    d = choice.as_dict()
    cond = d["mix"]["conditions"][0]
    assert cond["road"]["convention"] == "iso8608"
    assert cond["road_intensity_q"] == pytest.approx(ROAD_C.intensity(V60))
    assert d["transducer"]["L"] == 2e-3 and d["transducer"]["R_e"] is None
    json.dumps(regenopt.io.json_ready(d))


# --------------------------------------------------------------------------- command line

L0_TOML = """[transducer]
name = "ref-ballscrew-L0"
k_e = 0.1
k_t = 0.1
R = 0.5
lead = 0.010
L = 0.0
J = 3e-5
c_p = 150.0
"""


def _run_json(capsys, argv):
    status = cli_main(argv)
    out = capsys.readouterr().out
    return status, json.loads(out)


def test_cli_json_preset(capsys):
    status, d = _run_json(capsys, ["resistance", "--transducer", "ref-ballscrew", "--road", "C",
                                   "--speed-mph", "60", "--json"])
    assert status == 0
    for key in ("load_resistance_ohm", "power_electrical_W", "efficiency",
                "binding_constraint", "feasible"):
        assert key in d
    assert d["feasible"] is True and d["binding_constraint"] is None
    # second method: Brent's scalar minimisation of -P_e over log R_e, on the electrical power
    # of regenopt.h2.evaluate itself (no selection code), tolerance 1e-10 in log R_e; the
    # optimum is flat (P_e is quadratic near it), so R_e agrees to ~1e-5 and P_e to ~1e-10
    import scipy.optimize

    def minus_power(u):
        return -ro.evaluate(CAR, REF.with_load(math.exp(u)), ROAD_C, V60,
                            weighting=None).power_electrical_W

    res = scipy.optimize.minimize_scalar(minus_power, bracket=(1.0, 1.3, 1.6), tol=1e-10)
    assert d["load_resistance_ohm"] == pytest.approx(math.exp(res.x), rel=2e-5)
    assert d["power_electrical_W"] == pytest.approx(-res.fun, rel=1e-9)
    # L = 2 mH: just above the L = 0 closed form R_e* = sqrt(R^2 + R M^2 k_e k_t / c_p)
    # (DESIGN.md), written here from the preset's parameters
    closed = math.sqrt(REF.R**2 + REF.R * REF.M**2 * REF.k_e * REF.k_t / REF.c_p)
    assert d["closed_form_load_resistance_ohm"] == pytest.approx(closed, rel=1e-12)
    assert 1e-4 < d["load_resistance_ohm"] / closed - 1 < 1e-2


def test_shipped_example_files_load():
    here = ROOT / "studies" / "load_resistance"
    t = ro.get_transducer(str(here / "ref-ballscrew-L0.toml"))
    assert t == dataclasses.replace(REF, L=0.0, name="ref-ballscrew-L0")
    mix = load_mix(here / "mix-commute.toml")
    assert len(mix.conditions) == 24 and mix.share == "distance"


def test_cli_json_toml_transducer_l0_matches_closed_form(capsys, tmp_path):
    path = tmp_path / "l0.toml"
    path.write_text(L0_TOML)
    status, d = _run_json(capsys, ["resistance", "--transducer", str(path), "--road", "C",
                                   "--speed-mph", "60", "--json"])
    assert status == 0
    expected = optimal_load_resistance(M=2 * math.pi / 0.010, k_t=0.1, R=0.5, c_p=150.0)
    assert d["load_resistance_ohm"] == pytest.approx(expected, rel=1e-6)
    status, d = _run_json(capsys, ["resistance", "--transducer", str(path), "--road", "C",
                                   "--speed-mph", "60", "--max-stroke-3sigma", "0.04",
                                   "--max-current-rms", "8", "--json"])
    assert status == 0 and d["binding_constraint"] == "stroke_3sigma"
    assert d["load_resistance_ohm"] < expected


def test_cli_infeasible_exit_1_and_mix(capsys, tmp_path):
    status, d = _run_json(capsys, ["resistance", "--transducer", "ref-ballscrew", "--road", "D",
                                   "--speed-mph", "80", "--max-stroke-3sigma", "0.06",
                                   "--max-current-rms", "20", "--json"])
    assert status == 1 and d["feasible"] is False and d["load_resistance_ohm"] is None
    assert d["conflicting_limits"] == [["stroke_3sigma", "current_rms"]]
    mix = tmp_path / "mix.toml"
    mix.write_text('[mix]\nroads = ["B", "D"]\nspeeds_mph = [40, 80]\n')
    status, d = _run_json(capsys, ["resistance", "--transducer", "ref-ballscrew", "--mix",
                                   str(mix), "--max-stroke-3sigma", "0.08", "--json"])
    assert status == 0 and d["binding_condition"] == "ISO 8608 class D, 80 mph"
    assert d["schedule"]["gain_W"] > 0 and len(d["schedule"]["table"]) == 4


def test_cli_out_writes_files(tmp_path, capsys):
    status = cli_main(["resistance", "--transducer", "ref-ballscrew", "--road", "C",
                       "--speed-mph", "60", "--max-current-rms", "5", "--out", str(tmp_path)])
    assert status == 0
    out = capsys.readouterr().out
    assert "binding constraint: current_rms" in out
    for name in ("resistance_sweep.csv", "resistance_sweep.png", "resistance_schedule.csv",
                 "resistance.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    record = json.loads((tmp_path / "resistance.json").read_text())
    assert record["provenance"]["convention"] == ["iso8608"]
    # the conditions are described in the sidecar (the CSV is plain: tests/test_csv_outputs.py)
    side = json.loads((tmp_path / "resistance_sweep.json").read_text())
    assert any("q = 1.3554e-03 m^2/s" in line for line in side["notes"])


@pytest.mark.parametrize("argv,needle", [
    (["--transducer", "ref-ballscrew", "--road", "C", "--speed-mph", "60",
      "--max-stroke-3sigma", "-1"], "--max-stroke-3sigma: must be > 0 [m]"),
    (["--road", "C", "--speed-mph", "60"], "needs --transducer"),
    (["--transducer", "ref-ballscrew", "--road", "C"], "give a road"),
    (["--transducer", "nope", "--road", "C", "--speed-mph", "60"], "transducer preset 'nope'"),
    (["--transducer", "ref-ballscrew", "--load-resistance", "3", "--road", "C", "--speed-mph",
      "60"], "--load-resistance does not apply"),
    (["--transducer", "ref-ballscrew", "--damping", "1000", "--road", "C", "--speed-mph", "60"],
     "not allowed with argument --transducer"),
    (["--transducer", "ref-ballscrew", "--road", "C", "--speed-mph", "60", "--weighting",
      "iso2631", "--r-min", "10", "--r-max", "1"], "R_e_max must be > R_e_min"),
])
def test_cli_bad_input_one_line_exit_2(capsys, argv, needle):
    try:
        status = cli_main(["resistance", *argv])
    except SystemExit as exc:  # argparse errors exit from the parser (one line, status 2)
        status = exc.code
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and needle in err


def test_cli_subprocess_bad_mix_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[mix]\nroads = ["C"]\nspeed_mph = [50]\n')
    proc = subprocess.run([sys.executable, "-m", "regenopt", "resistance", "--transducer",
                           "ref-ballscrew", "--mix", str(bad)], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "unknown key 'speed_mph'" in proc.stderr


# --------------------------------------------------------------------------- study, notebook

@pytest.mark.slow
def test_study_quick(tmp_path, capsys):
    from regenopt.studies.load_resistance import main

    assert main(["--quick", "--out", str(tmp_path)]) == 0
    for name in ("inductance.csv", "inductance.png", "schedule.csv", "schedule.png",
                 "sweep_worst.png", "infeasible.json", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["fixed"]["binding_constraint"] == "stroke_3sigma"
    assert summary["infeasible_case"]["conflicting_limits"] == [["stroke_3sigma",
                                                                  "current_rms"]]
    assert summary["inductance"]["relative_shift"][0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.slow
def test_notebook_executes():
    text, image_cells = execute_notebook("load_resistance")
    assert "binding constraint: stroke_3sigma" in text
    images = len(image_cells)
    assert images == 3


# --------------------------------------------------------------------------- half car: R_e per axle
#
# References: at dynamic index 1 (I_pitch = m_body a b) the half car is exactly two quarter cars
# (regenopt.params.HalfCar.equivalent_quarter_cars; tests/test_half_car.py), so the total power
# is the sum of two independent axle powers and every per-corner limit involves one axle only:
# the per-axle optima are the two quarter-car selections of the one-dimensional search above.
# With L > 0 the half car's Lyapunov solve repeats the flat power optimum to about 1e-6 in R_e
# (as the quarter car's, see power_optimal_resistance); a limit crossing is exact to ~1e-10.

HALF = ro.get_vehicle("zuo2013-half-car")
HALF_DI1 = dataclasses.replace(HALF, I_pitch=HALF.m_body * HALF.a * HALF.b)
ONE_C60 = OperatingMix.single(ROAD_C, V60)


def _axle_choice(vehicle, limits=None, **kw):
    from regenopt.resistance import select_axle_resistances

    return select_axle_resistances(vehicle, REF, ONE_C60, limits=limits, **{"n_grid": 9, **kw})


def test_half_car_dynamic_index_1_axles_are_the_quarter_car_optima():
    assert HALF_DI1.dynamic_index == pytest.approx(1.0, rel=1e-15)
    choice = _axle_choice(HALF_DI1, weighting=None)
    assert choice.feasible and choice.binding_constraint is None
    quarter = {c: power_optimal_resistance(q, REF, ROAD_C, V60)
               for c, q in HALF_DI1.equivalent_quarter_cars().items()}
    for c, q in quarter.items():
        assert choice.load_resistance_ohm[c] == pytest.approx(q.load_resistance_ohm, rel=3e-6)
        assert choice.corner_power_electrical_W[c] == pytest.approx(q.power_electrical_W,
                                                                    rel=1e-10)
    assert choice.power_electrical_W == pytest.approx(
        sum(q.power_electrical_W for q in quarter.values()), rel=1e-10)


def test_half_car_binding_per_axle_limit_names_the_corner():
    # unconstrained 3 sigma strokes at dynamic index 1: front 0.0496 m, rear 0.0449 m, so a
    # 0.047 m limit binds at the front only
    limits = Limits(max_stroke_3sigma=0.047)
    choice = _axle_choice(HALF_DI1, limits, weighting=None)
    assert choice.feasible
    assert choice.binding_constraint == "front.stroke_3sigma"
    assert choice.binding_constraints == ("front.stroke_3sigma",)
    q = HALF_DI1.equivalent_quarter_cars()
    front = select_load_resistance(q["front"], REF, ROAD_C, V60, limits=limits, weighting=None)
    rear = select_load_resistance(q["rear"], REF, ROAD_C, V60, limits=limits, weighting=None)
    assert front.binding_constraint == "stroke_3sigma" and rear.binding_constraint is None
    assert choice.load_resistance_ohm["front"] == pytest.approx(front.load_resistance_ohm,
                                                                rel=1e-8)
    assert choice.load_resistance_ohm["rear"] == pytest.approx(rear.load_resistance_ohm,
                                                               rel=3e-6)
    values = {n: v for n, v, _, _ in choice.limit_values}
    assert values["front.stroke_3sigma"] == pytest.approx(0.047, rel=1e-9)
    assert values["rear.stroke_3sigma"] < 0.047
    d = json.loads(json.dumps(choice.as_dict()))
    assert set(d["load_resistance_ohm"]) == {"front", "rear"}
    assert d["binding_constraint"] == "front.stroke_3sigma" and d["per"] == "vehicle"
    assert d["indices"]["corners"]["front"]["stroke_rms_m"] == pytest.approx(0.047 / 3, rel=1e-9)


def test_half_car_coupled_answer_is_feasible_and_not_beaten_nearby():
    """The preset (dynamic index 0.92): axles coupled through pitch, limits at both corners and
    comfort at the driver's seat. No feasible point of the grid or of a ring around the answer
    has more power (an independent check by direct evaluate calls)."""
    limits = Limits(max_stroke_3sigma=0.045, max_comfort=1.2)
    choice = _axle_choice(HALF, limits)
    assert choice.feasible and choice.comfort_at == "driver"
    assert choice.binding_constraint in ("front.stroke_3sigma", "rear.stroke_3sigma")
    r = choice.load_resistance_ohm
    best = choice.power_electrical_W
    assert np.all(choice.grid_power_W[choice.grid_feasible] <= best * (1 + 1e-12))

    def power_if_feasible(rf, rr, slack=1e-9):  # the answer sits on a limit, to ~1e-12
        p = ro.evaluate(HALF, {"front": REF.with_load(rf), "rear": REF.with_load(rr)}, ROAD_C,
                        V60)
        ok = (3 * p.corners["front"].stroke_rms_m <= 0.045 * (1 + slack)
              and 3 * p.corners["rear"].stroke_rms_m <= 0.045 * (1 + slack)
              and p.points["driver"]["comfort_weighted_rms_m_s2"] <= 1.2 * (1 + slack))
        return p.power_electrical_W if ok else -math.inf

    assert power_if_feasible(r["front"], r["rear"]) == pytest.approx(best, rel=1e-12)
    for angle in np.linspace(0.0, 2 * math.pi, 12, endpoint=False):
        for radius in (1e-3, 3e-2):
            rf = r["front"] * math.exp(radius * math.cos(angle))
            rr = r["rear"] * math.exp(radius * math.sin(angle))
            assert power_if_feasible(rf, rr, slack=0.0) <= best * (1 + 1e-9)


def test_half_car_infeasible_names_conflicting_corner_limits():
    choice = _axle_choice(HALF, Limits(max_stroke_3sigma=0.03, max_current_rms=3.0),
                          weighting=None)
    assert not choice.feasible and choice.load_resistance_ohm is None
    assert set(choice.conflicting_limits) == {("front.stroke_3sigma", "front.current_rms"),
                                              ("rear.stroke_3sigma", "rear.current_rms")}
    assert "conflicting limits" in choice.summary()


def test_half_car_dispatch_and_bad_input():
    from regenopt.resistance import resistance_sweep

    choice = select_load_resistance(HALF_DI1, REF, ROAD_C, V60, weighting=None, n_grid=9)
    assert set(choice.load_resistance_ohm) == {"front", "rear"} and choice.n_grid == 9
    with pytest.raises(ParameterError, match="comfort_at must be 'cg'.*driver.*got 'roof'"):
        _axle_choice(HALF, Limits(max_comfort=1.0), comfort_at="roof")
    with pytest.raises(ParameterError, match="comfort_at applies to a vehicle with body points"):
        select_load_resistance(CAR, REF, ROAD_C, V60, comfort_at="cg")
    with pytest.raises(ParameterError, match="a HalfCar gets one R_e per axle"):
        resistance_sweep(HALF, REF, ONE_C60)
    with pytest.raises(ParameterError, match="per-axle transducers need exactly the keys"):
        select_load_resistance(HALF, {"front": REF}, ROAD_C, V60)


def test_cli_half_car_json(capsys, tmp_path, monkeypatch):
    figures = capture_figures(monkeypatch, regenopt.io)   # the command imports it when writing
    status, d = _run_json(capsys, ["resistance", "--vehicle", "zuo2013-half-car", "--transducer",
                                   "ref-ballscrew", "--road", "C", "--speed-mph", "60",
                                   "--max-stroke-3sigma", "0.045", "--comfort-at", "cg",
                                   "--n-grid", "7", "--json", "--out", str(tmp_path)])
    assert status == 0 and d["search"]["n_grid"] == 7
    written = json.loads((tmp_path / "resistance.json").read_text())
    assert written["load_resistance_ohm"] == d["load_resistance_ohm"]
    lines = [x for x in (tmp_path / "resistance_grid.csv").read_text().splitlines()
             if not x.startswith("#")]
    assert lines[0] == ("front_load_resistance_ohm,rear_load_resistance_ohm,"
                        "power_electrical_W,feasible")
    grid = np.array([[float(v) for v in x.split(",")] for x in lines[1:]])
    assert grid.shape == (49, 4) and grid[:, 2].max() <= d["power_electrical_W"] * (1 + 1e-12)
    # the map shows the grid of resistance_grid.csv: its power range in the filled contours,
    # a cross on every infeasible grid point, the chosen pair as the star
    assert (tmp_path / "resistance_grid.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = figures["resistance_grid.png"].axes[0]
    levels = ax.collections[0].levels
    assert levels[0] <= grid[:, 2].min() and grid[:, 2].max() <= levels[-1]
    x, y = line_starting(ax, "a limit fails")
    bad = grid[grid[:, 3] == 0]
    np.testing.assert_allclose(np.array(sorted(zip(x, y))),
                               np.array(sorted(zip(bad[:, 0], bad[:, 1]))), rtol=1e-12)
    x, y = line_starting(ax, "chosen:")
    assert (x[0], y[0]) == (d["load_resistance_ohm"]["front"], d["load_resistance_ohm"]["rear"])
    assert set(d["load_resistance_ohm"]) == {"front", "rear"}
    assert d["binding_constraint"].split(".")[0] in ("front", "rear")
    assert d["comfort_at"] == "cg" and d["per"] == "vehicle"
    assert d["power_electrical_W"] == pytest.approx(sum(d["corner_power_electrical_W"].values()),
                                                    rel=1e-12)


def test_cli_comfort_at_for_quarter_car_is_one_line_exit_2(capsys):
    status = cli_main(["resistance", "--transducer", "ref-ballscrew", "--road", "C",
                       "--speed-mph", "60", "--comfort-at", "cg"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "--comfort-at applies to a half car" in err[0]


def test_half_car_evaluator_scaling_and_mix():
    """One reference evaluation per speed gives every road at that speed exactly (mean squares
    are proportional to q; the wheelbase delay depends on the speed only): against direct
    evaluate calls. A two-speed mix: its expectation is the time-weighted sum of direct
    evaluations at the answer."""
    from regenopt.resistance import _AxleEvaluator, select_axle_resistances

    ev = _AxleEvaluator(HALF, REF, "iso2631")
    cond = OperatingCondition(road=ROAD_D, speed=V80)
    u = (math.log(2.0), math.log(5.0))
    direct = ro.evaluate(HALF, {"front": REF.with_load(2.0), "rear": REF.with_load(5.0)}, ROAD_D,
                         V80).flat()
    for name in ("power_electrical_W", "rear.stroke_rms_m", "front.current_rms_A",
                 "driver.comfort_weighted_rms_m_s2", "pitch_accel_rms_rad_s2"):
        assert ev.value(u, cond, name) == pytest.approx(direct[name], rel=1e-11)
    mix = OperatingMix(conditions=(OperatingCondition(road=ROAD_C, speed=V60, weight=2.0),
                                   OperatingCondition(road=ROAD_D, speed=V80, weight=1.0)))
    choice = select_axle_resistances(HALF, REF, mix, limits=Limits(max_stroke_3sigma=0.06),
                                     weighting=None, n_grid=7)
    assert choice.feasible and choice.binding_condition == mix.conditions[1].label
    r = choice.load_resistance_ohm
    powers = [ro.evaluate(HALF, {"front": REF.with_load(r["front"]),
                                 "rear": REF.with_load(r["rear"])}, c.road, c.speed,
                          weighting=None).power_electrical_W for c in mix.conditions]
    assert choice.power_electrical_W == pytest.approx(
        float(mix.time_shares() @ powers), rel=1e-11)


def test_cli_half_car_transducer_per_axle(capsys, tmp_path):
    light = tmp_path / "light.toml"
    light.write_text('[transducer]\nname = "light"\nk_e = 0.08\nk_t = 0.08\nlead = 0.01\n'
                     'R = 0.4\nL = 0.001\nJ = 2e-5\nc_p = 100.0\n')
    status, d = _run_json(capsys, ["resistance", "--vehicle", "zuo2013-half-car", "--transducer",
                                   f"front=ref-ballscrew,rear={light}", "--road", "C",
                                   "--speed-mph", "60", "--n-grid", "7", "--json"])
    assert status == 0
    assert d["transducer"]["front"]["name"] == "ref-ballscrew"
    assert d["transducer"]["rear"]["name"] == "light"
    assert d["closed_form_load_resistance_ohm"]["rear"] == pytest.approx(
        closed_form_resistance(ro.get_transducer(str(light))), rel=1e-12)
    status = cli_main(["resistance", "--transducer", "front=ref-ballscrew,rear=ref-ballscrew",
                       "--road", "C", "--speed-mph", "60"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "quarter car with one corner" in err[0]


def test_half_car_schedule_never_worse_than_the_fixed_pair():
    """Per condition the best pair beats (or equals) the fixed pair; where the fixed pair's
    binding limit binds, the two coincide (the same problem)."""
    from regenopt.resistance import schedule_axle_resistances

    mix = OperatingMix(conditions=(OperatingCondition(road=ROAD_C, speed=V60),
                                   OperatingCondition(road=ROAD_D, speed=V60)))
    sched = schedule_axle_resistances(HALF, REF, mix, limits=Limits(max_stroke_3sigma=0.06),
                                      weighting=None, n_grid=7)
    assert sched.feasible and sched.gain_W > 0
    fixed = sched.fixed
    assert fixed.binding_condition == mix.conditions[1].label
    for ch, perf in zip(sched.per_condition, fixed.performances):
        assert ch.power_electrical_W >= perf.power_electrical_W * (1 - 1e-9)
    rough = sched.per_condition[1]
    for c in ("front", "rear"):
        assert rough.load_resistance_ohm[c] == pytest.approx(fixed.load_resistance_ohm[c],
                                                             rel=1e-6)
    d = json.loads(json.dumps(sched.as_dict()))
    assert set(d["table"][0]["load_resistance_ohm"]) == {"front", "rear"}
    assert d["scheduled_power_W"] == pytest.approx(
        float(mix.time_shares() @ [ch.power_electrical_W for ch in sched.per_condition]),
        rel=1e-12)
