"""Figures of the load-resistance selection (:mod:`regenopt.resistance`).

Each function returns a :class:`matplotlib.figure.Figure` (not managed by pyplot); write it with
:func:`regenopt.io.save_figure`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.ticker import LogLocator

from .plotting import label_axis, new_figure
from .indices import index_spec
from .resistance import (COMFORT_AT_CG, SWEEP_CURVES, AxleResistanceChoice,
                         InductanceDeparture, ResistanceSchedule, ResistanceSweep)

__all__ = ["plot_sweep", "plot_schedule", "plot_inductance", "plot_axle_map"]

_MINOR = LogLocator(subs=(2.0, 5.0))
_BAND = dict(color="tab:green", alpha=0.12, lw=0)
_LIMIT_STYLE = dict(color="tab:red", ls="--", lw=1.2)

# panel: (curve key, short y label, scale, limit name); titles and units come from
# :data:`regenopt.resistance.SWEEP_CURVES` (the index registry's labels and units)
_PANELS = (
    ("power_electrical_W", "P_e", 1.0, None),
    ("efficiency", "P_e / P_mech", 1.0, None),
    ("comfort_weighted_rms_m_s2", "RMS accel.", 1.0, "comfort"),
    ("handling_rms", "RMS tyre load ratio", 1.0, "handling"),
    ("stroke_3sigma_m", "3σ stroke", 1e3, "stroke_3sigma"),
    ("current_rms_A", "RMS current", 1.0, "current_rms"),
    ("voltage_rms_V", "RMS voltage", 1.0, "voltage_rms"),
)
_PREFIX = {1.0: "", 1e3: "m"}  # scale -> SI prefix of the displayed unit


def _panel_unit(key: str, scale: float) -> str:
    """Displayed unit of a sweep curve: the registry unit, scaled, m/s^2 as m/s²."""
    unit = SWEEP_CURVES[key][1]
    if unit == "-":
        return unit
    return (_PREFIX[scale] + unit).replace("^2", "²")


def plot_sweep(sweep: ResistanceSweep, *, title: str | None = None) -> Any:
    """P_e, efficiency, comfort, handling, 3σ stroke and current (and voltage) against R_e.

    Log R_e axis; the feasible band (every limit met) shaded green, limits dashed red, the
    chosen R_e solid black, the unconstrained power optimum dotted grey. The voltage panel is
    drawn when a voltage limit is set.
    """
    choice = sweep.choice
    r = sweep.load_resistance_ohm
    active = choice.limits.active()
    keys = {k for k, _ in sweep.curves}
    panels = [p for p in _PANELS if p[0] in keys
              and (p[0] != "voltage_rms_V" or "voltage_rms" in active)]
    ncols = 2
    nrows = (len(panels) + ncols - 1) // ncols
    fig, axes = new_figure(nrows, ncols, width=4.6, height=2.5, sharex=True)
    flat = list(axes.flat)
    is_mix = len(choice.mix.conditions) > 1
    for ax, (key, label, scale, lim) in zip(flat, panels):
        heading, unit = SWEEP_CURVES[key][0], _panel_unit(key, scale)
        if is_mix:
            heading = (f"{heading}: time-weighted mean" if lim is None
                       else f"{heading}: worst condition")
        ax.set_title(heading, fontsize=9)
        for lo, hi in choice.feasible_intervals:
            ax.axvspan(lo, hi, **_BAND)
        ax.plot(r, scale * sweep.curve(key), color="tab:blue")
        if lim is not None and lim in active:
            ax.axhline(scale * active[lim], **_LIMIT_STYLE)
        ax.axvline(choice.unconstrained_ohm, color="0.45", ls=":", lw=1.4)
        if choice.feasible:
            ax.axvline(choice.load_resistance_ohm, color="k", lw=1.2)
        ax.set_xscale("log")
        ax.xaxis.set_minor_locator(_MINOR)  # fewer minor ticks: they dominate the draw time
        label_axis(ax, y=(label, unit))
    for ax in flat[len(panels):]:
        ax.axis("off")
    for ax in flat[max(len(panels) - ncols, 0):len(panels)]:
        label_axis(ax, x=("load resistance R_e", "Ω"))
        ax.tick_params(labelbottom=True)
    ax0 = flat[0]
    handles = [
        ax0.plot([], [], color="tab:blue", label="index")[0],
        ax0.fill_between([], [], [], label="feasible band (all limits met)", **_BAND),
        ax0.plot([], [], label="limit", **_LIMIT_STYLE)[0],
        ax0.plot([], [], color="0.45", ls=":", lw=1.4, label="unconstrained optimum")[0],
    ]
    if choice.feasible:
        handles.append(ax0.plot([], [], color="k", lw=1.2, label="chosen R_e")[0])
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=9)
    if choice.feasible:
        answer = (f"chosen R_e = {choice.load_resistance_ohm:.4g} Ω, "
                  f"P_e = {choice.power_electrical_W:.4g} W per corner, "
                  f"binding: {choice.binding_constraint or 'none'}")
    else:
        answer = "no feasible R_e; conflicting limits: " + "; ".join(
            " + ".join(s) for s in choice.conflicting_limits)
    mix = choice.mix
    head = title or (mix.conditions[0].label if len(mix.conditions) == 1
                     else f"operating mix {mix.name or ''} ({len(mix.conditions)} conditions)")
    fig.suptitle(f"{head}\n{answer}", fontsize=10)
    return fig


def plot_schedule(schedule: ResistanceSchedule, *, title: str | None = None) -> Any:
    """Scheduled R_e per condition and the power it gains over the best fixed R_e, vs speed.

    One line per road; markers shrink from road to road so that coinciding lines stay visible.
    A cross marks a condition with no feasible R_e.
    """
    from .units import to_mph

    mix = schedule.fixed.mix
    fig, (ax_r, ax_p) = new_figure(1, 2, width=4.8, height=3.6)
    roads: dict[str, list[int]] = {}
    for k, c in enumerate(mix.conditions):
        roads.setdefault(c.road.label, []).append(k)
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
              "tab:pink", "tab:olive"]
    markers = ["o", "s", "^", "D", "v", "P", "X", "*"]
    fixed_perf = schedule.fixed.performances
    for j, (label, idx) in enumerate(roads.items()):
        color, marker = colors[j % len(colors)], markers[j % len(markers)]
        size = max(9.0 - 1.6 * j, 3.0)
        idx = sorted(idx, key=lambda k: mix.conditions[k].speed)
        v = np.array([to_mph(mix.conditions[k].speed) for k in idx])
        rr = np.array([np.nan if schedule.per_condition[k].load_resistance_ohm is None
                       else schedule.per_condition[k].load_resistance_ohm for k in idx])
        short = label.replace("ISO 8608 ", "")
        ax_r.plot(v, rr, marker=marker, ms=size, mfc="none", color=color, label=short)
        bad = np.isnan(rr)
        if bad.any():
            ax_r.plot(v[bad], [schedule.fixed.unconstrained_ohm] * int(bad.sum()), "x",
                      color=color, ms=9, mew=2)
        if fixed_perf:
            gain = [100.0 * (schedule.per_condition[k].power_electrical_W
                             / fixed_perf[k].power_electrical_W - 1.0)
                    if schedule.per_condition[k].feasible else np.nan for k in idx]
            ax_p.plot(v, gain, marker=marker, ms=size, mfc="none", color=color, label=short)
    if schedule.fixed.feasible:
        ax_r.axhline(schedule.fixed.load_resistance_ohm, color="k", ls="--", lw=1.2,
                     label=f"best fixed R_e = {schedule.fixed.load_resistance_ohm:.3g} Ω")
    ax_r.axhline(schedule.fixed.unconstrained_ohm, color="0.45", ls=":", lw=1.4,
                 label=f"unconstrained optimum {schedule.fixed.unconstrained_ohm:.3g} Ω")
    label_axis(ax_r, x=("speed", "mph"), y=("scheduled load resistance R_e", "Ω"))
    label_axis(ax_p, x=("speed", "mph"), y=("power gained over the fixed R_e", "%"))
    # legends below the panels, never over the points
    ax_r.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=1)
    if fixed_perf:
        ax_p.legend(fontsize=8, title="road", title_fontsize=8, loc="upper center",
                    bbox_to_anchor=(0.5, -0.2), ncol=2)
    else:
        ax_p.text(0.5, 0.5, "no feasible fixed R_e", transform=ax_p.transAxes, ha="center")
    if schedule.gain_W is not None:
        sub = (f"the schedule gains {schedule.gain_W:.3g} W ({100 * schedule.gain_fraction:.2g} %)"
               " per corner over the best fixed R_e")
    else:
        sub = "x: no feasible R_e in that condition"
    fig.suptitle(title or f"scheduled load resistance: {sub}", fontsize=10)
    return fig


def plot_inductance(dep: InductanceDeparture, *, title: str | None = None) -> Any:
    """Shift of the power-optimal R_e and power lost by using the L = 0 closed form, vs L."""
    fig, (ax_r, ax_p) = new_figure(1, 2, width=4.4, height=3.4)
    L_mH = 1e3 * dep.inductance_H
    ax_r.plot(L_mH, dep.optimal_ohm, "o-", label="exact model optimum")
    ax_r.axhline(dep.closed_form_ohm, color="k", ls="--", lw=1.2,
                 label=f"closed form (L = 0) = {dep.closed_form_ohm:.4g} Ω")
    label_axis(ax_r, x=("coil inductance L", "mH"), y=("power-optimal R_e", "Ω"))
    ax_r.legend(fontsize=8)
    pos = L_mH > 0  # log axes: the L = 0 point is the closed form itself (zero change)
    ax_p.loglog(L_mH[pos], 100 * np.abs(dep.relative_shift[pos]), "o-",
                label="shift of the optimal R_e")
    ax_p.loglog(L_mH[pos], 100 * np.abs(dep.power_loss_fraction[pos]), "s--",
                label="power lost by using the closed form")
    label_axis(ax_p, x=("coil inductance L (log)", "mH"), y=("relative change", "%"))
    ax_p.legend(fontsize=8)
    for ax in (ax_r, ax_p):
        ax.axvline(1e3 * dep.transducer.L, color="0.6", lw=1, ls=":")
    ax_r.text(1e3 * dep.transducer.L, ax_r.get_ylim()[1], f" {dep.transducer.name}",
              fontsize=8, va="top", color="0.4")
    fig.suptitle(title or f"inductance: {dep.transducer.name}, {dep.condition.label}",
                 fontsize=10)
    return fig


def plot_axle_map(choice: AxleResistanceChoice, *, title: str | None = None) -> Any:
    """Half car: expected total electrical power on the search grid of (front, rear) R_e.

    Log axes; filled contours of the power, the grid points where a limit fails marked with
    grey crosses, the chosen pair a black star, the unconstrained optimum a grey circle.
    """
    front, rear = choice.transducers   # the axles (one R_e each)
    rf, rr = choice.grid_ohm
    fig, ax = new_figure(1, 1, width=6.0, height=4.8)
    power = choice.grid_power_W.T  # rows: rear, columns: front
    filled = ax.contourf(rf, rr, power, levels=20, cmap="viridis")
    bar = fig.colorbar(filled, ax=ax)
    spec = index_spec("power_electrical_W", multi_corner=True)
    bar.set_label(f"{spec.label} [{spec.unit}]")
    bad = ~choice.grid_feasible.T
    if bad.any():
        F, R = np.meshgrid(rf, rr)
        ax.plot(F[bad], R[bad], "x", color="0.75", ms=4, mew=0.8,
                label="a limit fails (grid point)")
    ax.plot([choice.unconstrained_ohm[front]], [choice.unconstrained_ohm[rear]], "o",
            mfc="none", mec="0.85", ms=10, mew=1.6, label="unconstrained optimum")
    if choice.feasible:
        r = choice.load_resistance_ohm
        ax.plot([r[front]], [r[rear]], "*", color="k", mec="w", ms=14,
                label=f"chosen: {r[front]:.4g} Ω {front}, {r[rear]:.4g} Ω {rear}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    label_axis(ax, x=(f"{front} load resistance R_e", "Ω"),
               y=(f"{rear} load resistance R_e", "Ω"))
    ax.legend(fontsize=8, loc="lower left")
    where = "the CG" if choice.comfort_at == COMFORT_AT_CG else choice.comfort_at
    if choice.feasible:
        answer = (f"P_e = {choice.power_electrical_W:.4g} W (both axles), binding: "
                  f"{', '.join(choice.binding_constraints) or 'none'}")
    else:
        answer = "no feasible pair; conflicting limits: " + "; ".join(
            " + ".join(x) for x in choice.conflicting_limits)
    mix = choice.mix
    head = title or (mix.conditions[0].label if len(mix.conditions) == 1
                     else f"operating mix {mix.name or ''} ({len(mix.conditions)} conditions)")
    fig.suptitle(f"{choice.vehicle.name or 'half car'}: one R_e per axle, {head}\n{answer}\n"
                 f"limits per corner, comfort at {where}", fontsize=9)
    return fig
