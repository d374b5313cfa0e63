"""Controlled regenerative dampers on the comfort × handling × electrical-power plane.

Reference case (docs/controlled.md): the zuo2013-midsize quarter car with the ``ref-ballscrew``
transducer (L = 2 mH, J M² = 11.8 kg, c_p = 150 N s/m), ISO 8608 class C road at 20 m/s,
ISO 2631-1 Wk comfort weighting, white road velocity. The converter holds loads in
[0, 60] Ohm (:class:`regenopt.control_laws.LoadRange`, 256 levels).

* the passive loads: R_e swept over the range, every index exact by :func:`regenopt.h2.evaluate`;
* the laws, simulated by :func:`regenopt.simulate.simulate_controlled` with 95 % batch-means
  intervals: skyhook, groundhook, and the clipped H2-optimal force (``lqr``: the gain of
  :func:`regenopt.lmi.h2_state_feedback` on the same car with an ideal actuator in parallel with
  the transducer's parasitic damping);
* the active bound (:func:`regenopt.lmi.active_front`, an ideal actuator in the transducer's
  place), which no controller of this hardware can beat in its weighted objective
  (:func:`weighted_objective`; checked by :func:`check_bound`).

Run ``python -m studies.controlled --out out/controlled`` (writes ``controlled.png`` and
``controlled.json``) and ``--markdown`` for the table of docs/controlled.md.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..control_laws import Groundhook, LoadRange, Skyhook, StateFeedback
from ..h2 import evaluate
from ..indices import label_of, unit_of
from ..io import provenance, save_figure, write_json
from ..lmi import ActiveWeights, ObjectiveScales, active_front, active_plant, h2_state_feedback
from ..model import build_model
from ..params import get_transducer, get_vehicle
from ..road import Road

__all__ = ["ReferenceCase", "LawPoint", "reference_laws", "simulate_laws", "passive_sweep",
           "weighted_objective", "check_bound", "plane_figure", "markdown_table", "main"]

#: Indices on the plane, with the stroke and the power.
REPORTED = ("comfort_weighted_rms_m_s2", "handling_rms", "stroke_rms_m", "power_electrical_W",
            "power_mechanical_W", "screw_force_rms_N")


@dataclass(frozen=True, kw_only=True)
class ReferenceCase:
    """The hardware, road and simulation of the study (SI units).

    Attributes
    ----------
    vehicle, transducer : str
        Presets.
    nominal_load : float
        R_e of the nominal passive design [Ohm] (its covariance starts the runs).
    road_class : str
        ISO 8608 class.
    speed : float
        [m/s].
    load_range : LoadRange
    duration : float
        Simulated time per law [s].
    fs : float
        Sampling (control) frequency [Hz].
    seed : int
    weights : ActiveWeights
        Weights of the lqr gain and of the bound check.
    """

    vehicle: str = "zuo2013-midsize"
    transducer: str = "ref-ballscrew"
    nominal_load: float = 5.0
    road_class: str = "C"
    speed: float = 20.0
    load_range: LoadRange = field(default_factory=lambda: LoadRange(R_min=0.0, R_max=60.0))
    duration: float = 600.0
    fs: float = 1000.0
    seed: int = 1
    weights: ActiveWeights = field(
        default_factory=lambda: ActiveWeights(comfort=1.0, handling=1.0, stroke=1.0, force=1.0))

    @property
    def road(self) -> Road:
        return Road.iso8608_class(self.road_class)

    def system(self) -> Any:
        """The transducer model at the nominal load."""
        transducer = get_transducer(self.transducer).with_load(self.nominal_load)
        return build_model(get_vehicle(self.vehicle), transducer, self.road, self.speed)

    def describe(self) -> dict[str, Any]:
        return {"vehicle": self.vehicle, "transducer": self.transducer,
                "nominal_load_ohm": self.nominal_load, "road": self.road.describe(),
                "speed_m_s": self.speed, "load_range": self.load_range.describe(),
                "duration_s": self.duration, "fs_Hz": self.fs, "seed": self.seed,
                "weights": self.weights.as_dict(), "input": "white"}


@dataclass(frozen=True)
class LawPoint:
    """One simulated law: its description and every index with its 95 % half-width."""

    name: str
    law: Mapping[str, Any]
    indices: Mapping[str, tuple[float, float]]

    def value(self, name: str) -> float:
        return self.indices[name][0]

    def half_width(self, name: str) -> float:
        return self.indices[name][1]


def reference_laws(case: ReferenceCase) -> list[Any]:
    """Skyhook (3000 N s/m), groundhook (2000 N s/m) and the clipped H2 state feedback."""
    transducer = get_transducer(case.transducer)
    plant = active_plant(get_vehicle(case.vehicle), case.road, case.speed,
                         damping=transducer.c_p + transducer.c_0)
    design = h2_state_feedback(plant, case.weights)
    return [Skyhook(c_sky=3000.0), Groundhook(c_ground=2000.0),
            StateFeedback.from_design(design, source={
                "synthesis": "regenopt.lmi.h2_state_feedback",
                "weights": case.weights.as_dict(),
                "parallel_damping_N_s_m": transducer.c_p + transducer.c_0})]


def simulate_laws(case: ReferenceCase, laws: Sequence[Any]) -> list[LawPoint]:
    """Simulate each law on the case (white input, same seed) with batch-means intervals."""
    from ..simulate import simulate_controlled

    system = case.system()
    out = []
    for law in laws:
        sim = simulate_controlled(system, law, case.load_range, duration=case.duration,
                                  fs=case.fs, seed=case.seed)
        out.append(LawPoint(name=law.kind, law=sim.describe(), indices=sim.confidence()))
    return out


def passive_sweep(case: ReferenceCase, n: int = 25) -> list[dict[str, float]]:
    """Exact indices of passive loads R_e over the range (equally spaced in damping)."""
    transducer = get_transducer(case.transducer)
    loads = LoadRange(R_min=case.load_range.R_min, R_max=case.load_range.R_max,
                      levels=n).resistances(transducer.R, transducer.k_e, transducer.k_t,
                                            transducer.M)
    car = get_vehicle(case.vehicle)
    rows = []
    for R in loads:
        perf = evaluate(car, transducer.with_load(float(R)), case.road, case.speed)
        rows.append({"R_e_ohm": float(R), **{k: float(getattr(perf, k)) for k in REPORTED}})
    return rows


#: Index of each weight of :class:`ActiveWeights` (the force: the screw force, i.e. all the
#: transducer's force but the separate damper c_0 — the ideal actuator's place in the bound).
_WEIGHTED = {"comfort": "comfort_weighted_rms_m_s2", "handling": "handling_rms",
             "stroke": "stroke_rms_m", "force": "screw_force_rms_N"}


def weighted_objective(indices: Mapping[str, Any], weights: ActiveWeights,
                       scales: ObjectiveScales = ObjectiveScales(), *, lower: bool = False
                       ) -> float:
    """J = Σ weight (index/scale)² of the bound's objective [-], from a design's indices.

    ``indices`` maps names to values or to (value, half-width) pairs; with ``lower`` every
    index is taken at the lower end of its interval (never below 0), so J is the lower end
    of the interval of J.
    """
    total = 0.0
    for term, name in _WEIGHTED.items():
        entry = indices[name]
        value, half = (entry if isinstance(entry, tuple) else (entry, 0.0))
        if lower:
            value = max(value - half, 0.0)
        total += getattr(weights, term) * (value / getattr(scales, term)) ** 2
    if weights.body_acceleration:
        raise ValueError("weighted_objective: the body_acceleration weight is not supported")
    return total


def check_bound(case: ReferenceCase, points: Sequence[LawPoint]) -> dict[str, Any]:
    """The bound J* of the case's weights and the lower end of each law's J (each >= J*?)."""
    transducer = get_transducer(case.transducer)
    plant = active_plant(get_vehicle(case.vehicle), case.road, case.speed,
                         damping=transducer.c_0)
    bound = h2_state_feedback(plant, case.weights)
    laws = {p.name: {"objective": weighted_objective(p.indices, case.weights),
                     "objective_lower": weighted_objective(p.indices, case.weights, lower=True)}
            for p in points}
    return {"bound_objective": bound.objective, "laws": laws,
            "beaten": [name for name, row in laws.items()
                       if row["objective_lower"] < bound.objective * (1 - 1e-6)]}


def bound_front(case: ReferenceCase, n: int = 12) -> list[dict[str, float]]:
    """The active bound on comfort and handling (an ideal actuator in the transducer's place)."""
    from ..lmi import weight_sweep

    transducer = get_transducer(case.transducer)
    plant = active_plant(get_vehicle(case.vehicle), case.road, case.speed,
                         damping=transducer.c_0)
    designs = active_front(plant, weight_sweep(n, handling_ratio=(1e-2, 1e2), stroke=1e-3,
                                               force=1e-3), on_inaccurate="warn")
    return [{"comfort_weighted_rms_m_s2": d.indices["comfort_weighted_rms_m_s2"],
             "handling_rms": d.indices["handling_rms"],
             "actuator_power_absorbed_W": d.actuator_power_absorbed_W}
            for d in designs if d.accurate]


def plane_figure(passive: Sequence[Mapping[str, float]], points: Sequence[LawPoint],
                 bound: Sequence[Mapping[str, float]] = ()) -> Any:
    """Comfort × handling and comfort × electrical power: passive loads, laws, bound."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 4.4), layout="constrained")
    ax_h, ax_p = fig.subplots(1, 2)
    c, h, pw = "comfort_weighted_rms_m_s2", "handling_rms", "power_electrical_W"
    pc = [r[c] for r in passive]
    ax_h.plot(pc, [r[h] for r in passive], "-o", ms=3, color="0.45",
              label="passive loads R_e (exact)")
    ax_p.plot(pc, [r[pw] for r in passive], "-o", ms=3, color="0.45")
    if bound:
        ax_h.plot([b[c] for b in bound], [b[h] for b in bound], "--", color="k",
                  label="active bound (ideal actuator)")
    markers = {"skyhook": "s", "groundhook": "^", "lqr": "D"}
    for p in points:
        kw = dict(fmt=markers.get(p.name, "o"), ms=7, capsize=3, label=f"{p.name} (95 % CI)")
        ax_h.errorbar(p.value(c), p.value(h), xerr=p.half_width(c), yerr=p.half_width(h), **kw)
        ax_p.errorbar(p.value(c), p.value(pw), xerr=p.half_width(c), yerr=p.half_width(pw),
                      **kw)
    ax_h.set_xlabel(f"{label_of(c)} [{unit_of(c)}]")
    ax_h.set_ylabel(f"{label_of(h)} [{unit_of(h)}]")
    ax_p.set_xlabel(f"{label_of(c)} [{unit_of(c)}]")
    ax_p.set_ylabel(f"{label_of(pw)} [{unit_of(pw)}]")
    for ax in (ax_h, ax_p):
        ax.grid(True, alpha=0.3)
    handles, labels = ax_h.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, frameon=False)
    return fig


def markdown_table(case: ReferenceCase, points: Sequence[LawPoint],
                   passive_at_mean: Mapping[str, Mapping[str, float]],
                   bound: Mapping[str, Any]) -> list[str]:
    """Rows of docs/controlled.md: each law ± half-width, the passive load of its mean R_e."""
    head = ["law", "mean R_e [Ohm]"] + [f"{k} [{unit_of(k)}]" for k in REPORTED[:4]] + [
        "J (lower end)", "passive at mean R_e: comfort, handling, P_e"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in points:
        cells = [p.name, f"{p.law['load_resistance_mean_ohm']:.2f}"]
        cells += [f"{p.value(k):.4g} ± {p.half_width(k):.2g}" for k in REPORTED[:4]]
        row = bound["laws"][p.name]
        cells.append(f"{row['objective']:.3f} ({row['objective_lower']:.3f})")
        ref = passive_at_mean[p.name]
        cells.append(f"{ref['comfort_weighted_rms_m_s2']:.4g}, {ref['handling_rms']:.4g}, "
                     f"{ref['power_electrical_W']:.4g}")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(f"Bound J* = {bound['bound_objective']:.3f} (weights "
                 f"{case.weights.as_dict()}); laws beyond it: "
                 f"{', '.join(bound['beaten']) or 'none'}.")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Simulate the laws of the reference case; print the table, write the figure."""
    parser = argparse.ArgumentParser(prog="python -m studies.controlled",
                                     description=main.__doc__)
    parser.add_argument("--out", metavar="DIR", help="write controlled.png and controlled.json")
    parser.add_argument("--duration", type=float, default=600.0, help="[s] per law")
    parser.add_argument("--fs", type=float, default=1000.0, help="[Hz]")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--bound-points", type=int, default=12,
                        help="points of the active bound front (0: none)")
    args = parser.parse_args(argv)
    case = ReferenceCase(duration=args.duration, fs=args.fs, seed=args.seed)
    points = simulate_laws(case, reference_laws(case))
    car, transducer = get_vehicle(case.vehicle), get_transducer(case.transducer)
    passive_at_mean = {}
    for p in points:
        perf = evaluate(car, transducer.with_load(p.law["load_resistance_mean_ohm"]), case.road,
                        case.speed)
        passive_at_mean[p.name] = {k: float(getattr(perf, k)) for k in REPORTED}
    bound = check_bound(case, points)
    print(f"# controlled laws: {case.describe()}")
    print("\n".join(markdown_table(case, points, passive_at_mean, bound)))
    if args.out:
        passive = passive_sweep(case)
        front = bound_front(case, args.bound_points) if args.bound_points else []
        out = Path(args.out)
        save_figure(plane_figure(passive, points, front), out / "controlled.png", dpi=150)
        write_json(out / "controlled.json", provenance(
            study="controlled", case=case.describe(),
            laws=[{"name": p.name, "law": dict(p.law),
                   "indices": {k: list(v) for k, v in p.indices.items()}} for p in points],
            passive_at_mean_load=passive_at_mean, bound=bound, passive_loads=passive,
            active_bound_front=front))
        print(f"wrote {out / 'controlled.png'} and {out / 'controlled.json'}", file=sys.stderr)
    return 0
