"""Issue 14, item 16: the top-level namespace has the entry points; results have short reprs."""

from __future__ import annotations

import math
import os
import pydoc
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import regenopt as ro

ROOT = Path(__file__).resolve().parents[1]

ENTRY_POINTS = {
    "optimize": ("solve_front", "get_problem", "DesignProblem", "Front"),
    "resistance": ("select_load_resistance", "analyse_resistance", "ResistanceChoice",
                   "OperatingMix", "Limits"),
    "lmi": ("active_front", "active_plant", "ActiveDesign"),
    "batch": ("batch_evaluate", "BatchEvaluator", "BatchResult"),
}


def test_import_stays_light():
    """``import regenopt`` loads none of the lazy modules (nor CasADi, cvxpy or scipy: about
    0.18 s of scipy.linalg waits until the first covariance)."""
    code = ("import sys, regenopt; print(' '.join(m for m in ('regenopt.optimize', "
            "'regenopt.resistance', 'regenopt.lmi', 'regenopt.batch', 'casadi', 'cvxpy', "
            "'scipy', 'matplotlib') if m in sys.modules))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == ""


@pytest.mark.parametrize("module, names", ENTRY_POINTS.items())
def test_entry_points_are_the_modules_objects(module, names):
    mod = __import__(f"regenopt.{module}", fromlist=["_"])
    for name in names:
        assert getattr(ro, name) is getattr(mod, name)
        assert name in ro.__all__ and name in dir(ro)


def test_help_lists_the_entry_points():
    text = pydoc.render_doc(ro, renderer=pydoc.plaintext)
    for names in ENTRY_POINTS.values():
        for name in names:
            assert name in text


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'solve_frontier'"):
        ro.solve_frontier  # noqa: B018


def test_performance_repr_shows_key_numbers_with_units():
    car = ro.get_vehicle("zuo2013-midsize")
    perf = ro.evaluate(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7), ro.mph(60))
    text = repr(perf)
    # seed Eq. (13): P = pi Gr V k1 = 98.2 W
    assert f"power_mechanical_W={math.pi * 64e-7 * ro.mph(60) * 182087:.4g} W" in text
    assert text.startswith("Performance(zuo2013 Gr = 6.4e-06, 26.82 m/s: ")
    assert f"stroke_rms_m={perf.stroke_rms_m:.4g} m" in text and len(text) < 200
    half = ro.evaluate(ro.get_vehicle("zuo2013-half-car"), ro.ViscousDamper(c=1388.0),
                       ro.Road.iso8608_class("C"), ro.mph(60))
    text = repr(half)
    assert text.startswith("VehiclePerformance(ISO 8608 class C, 26.82 m/s, corners front/rear")
    assert f"power_mechanical_W={half.power_mechanical_W:.4g} W" in text and len(text) < 250


def test_resistance_choice_repr():
    car = ro.get_vehicle("zuo2013-midsize")
    choice = ro.select_load_resistance(car, ro.get_transducer("ref-ballscrew"),
                                       ro.Road.iso8608_class("C"), ro.mph(60),
                                       limits=ro.Limits(max_stroke_3sigma=0.04))
    text = repr(choice)
    assert text == (f"ResistanceChoice(R_e={choice.load_resistance_ohm:.4g} Ohm, ISO 8608 "
                    f"class C, 60 mph: power_electrical_W={choice.power_electrical_W:.4g} W "
                    f"per corner, efficiency={choice.efficiency:.3g}, binding stroke_3sigma)")


def test_front_and_point_repr():
    from regenopt.optimize.front import FrontPoint

    point = FrontPoint(design={"R_e": 5.0, "lead": 0.01}, indices={},
                       objectives={"comfort_weighted_rms_m_s2": 1.2, "power_electrical_W": 90.0},
                       constraints={}, status="Solve_Succeeded", iterations=10, tradeoff={},
                       normal=[1.0, 1.0], constraint_multipliers={}, label="nbi")
    other = FrontPoint(**{**point.__dict__, "objectives": {"comfort_weighted_rms_m_s2": 0.9,
                                                            "power_electrical_W": 70.0}})
    front = ro.Front(problem={"name": "p", "objectives": [
        {"index": "comfort_weighted_rms_m_s2"}, {"index": "power_electrical_W"}]},
        points=(point, other), method="nbi")
    assert repr(point) == ("FrontPoint(nbi: R_e=5 Ohm, lead=0.01 m; "
                           "comfort_weighted_rms_m_s2=1.2 m/s^2, power_electrical_W=90 W; "
                           "Solve_Succeeded)")
    assert repr(front) == ("Front('p', nbi, 2 points, 0 failed: comfort_weighted_rms_m_s2 "
                           "0.9..1.2 m/s^2; power_electrical_W 70..90 W)")


def test_batch_result_repr():
    car = ro.get_vehicle("zuo2013-midsize")
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    res = ro.batch_evaluate(ro.model_structure(car, tr, road, "iso2631"),
                            ro.model_parameters(car, tr, road, ro.mph(60)),
                            {"R_e": np.array([2.0, 5.0, 20.0])})
    pe = res.indices["power_electrical_W"]
    text = repr(res)
    assert text.startswith("BatchResult(3 designs, 3 stable, variables R_e: ")
    assert f"power_electrical_W {pe.min():.4g}..{pe.max():.4g} W" in text
