"""Tests of regenopt.plotting: the helpers draw what they are given, in the units they say.

Reference values: unit factors from regenopt.units (1 mph = 0.44704 m/s exactly, 1 km/h = 1/3.6
m/s); the magnitude of a complex gain 3 + 4j is 5.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from regenopt import plotting as rp
from regenopt.errors import ParameterError

ROOT = Path(__file__).resolve().parents[1]


def test_speed_in_units() -> None:
    assert rp.speed_in([0.44704, 26.8224], "mph") == pytest.approx([1.0, 60.0], rel=1e-12)
    assert rp.speed_in(10.0, "km/h") == pytest.approx(36.0, rel=1e-12)
    with pytest.raises(ParameterError, match="speed unit must be one of m/s, km/h, mph; got 'kn'"):
        rp.speed_in(1.0, "kn")


def test_speed_sweep_figure_styles_and_secondary_axis() -> None:
    v = np.array([50.0, 100.0]) * 0.44704  # 50 and 100 mph [m/s]
    fig, ax = rp.speed_sweep_figure(v, [rp.Series([1.0, 2.0], "B", "good"),
                                        rp.Series([2.0, 4.0], "C", "average", color="r")],
                                    quantity=("power", "W"), note="convention x")
    try:
        good, avg = ax.lines
        assert good.get_linestyle() == "--" and avg.get_linestyle() == "-"
        assert list(good.get_xdata()) == pytest.approx([50.0, 100.0])
        assert ax.get_xlim() == pytest.approx((0.0, 100.0))
        assert ax.get_ylabel() == "power [W]"
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["B", "C"]
        top = ax.child_axes[0] if ax.child_axes else None
        assert top is not None and top.get_xlabel() == "speed [m/s]"
        fig.draw_without_rendering()  # the top axis maps 0-100 mph to 0-44.704 m/s
        assert top.get_xlim() == pytest.approx((0.0, 44.704), rel=1e-12)
    finally:
        assert isinstance(fig, Figure) and fig.canvas.manager is None  # not pyplot's


def test_sensitivity_and_frequency_figures() -> None:
    fig, ax = rp.sensitivity_figure([0.5, 1.0, 2.0], [rp.Series([0.7, 1.0, 1.4], "comfort")],
                                    parameter="damping c2")
    try:
        assert ax.get_xlabel() == "damping c2 / nominal [-]"
        assert len(ax.lines) == 3  # two reference lines + the curve
    finally:
        assert isinstance(fig, Figure) and fig.canvas.manager is None  # not pyplot's
    fig, ax = rp.frequency_response_figure([1.0, 10.0], [rp.Series(np.array([3 + 4j, 1j]), "H")],
                                           quantity=("|H|", "-"))
    try:
        assert list(ax.lines[0].get_ydata()) == pytest.approx([5.0, 1.0])
        assert ax.get_xscale() == "log" and ax.get_xlabel() == "frequency [Hz]"
    finally:
        assert isinstance(fig, Figure) and fig.canvas.manager is None  # not pyplot's


def test_shade_claim_adds_a_labelled_box() -> None:
    fig, ax = rp.new_figure()
    try:
        patch = rp.shade_claim(ax, (30, 70), (0.1, 0.15), "seed")
        assert patch.get_x() == 30 and patch.get_width() == 40
        assert patch.get_height() == pytest.approx(0.05) and patch.get_label() == "seed"
    finally:
        assert isinstance(fig, Figure) and fig.canvas.manager is None  # not pyplot's


#: Every regenopt module that draws figures (importing one must leave the backend alone).
FIGURE_MODULES = ("regenopt", "regenopt.plotting", "regenopt.optimize.plots",
                  "regenopt.resistance_plots", "regenopt.lmi", "regenopt.measure",
                  "regenopt.studies.zuo2013", "regenopt.studies.load_resistance",
                  "regenopt.studies.active_bound")


@pytest.mark.parametrize("backend", ["svg", "pdf"])
def test_importing_regenopt_leaves_the_backend_alone(backend: str) -> None:
    """A user's backend (MPLBACKEND, here non-Agg ones that work headless) survives the import
    and a figure written by the library; the library never imports pyplot."""
    code = ("import sys, tempfile, matplotlib\n"
            f"import {', '.join(FIGURE_MODULES)}\n"
            "from regenopt.io import save_figure\n"
            "fig, ax = regenopt.plotting.new_figure(); ax.plot([0, 1])\n"
            "save_figure(fig, tempfile.mkdtemp() + '/f.png')\n"
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)\n")
    env = {**os.environ, "MPLBACKEND": backend, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == [backend, "False"]


def test_figures_are_not_pyplot_figures_and_write_png(tmp_path) -> None:
    from regenopt.io import save_figure

    fig, ax = rp.new_figure(2, 1, sharex=True)
    assert isinstance(fig, Figure) and fig.canvas.manager is None and len(ax) == 2
    assert fig.get_layout_engine() is not None      # constrained layout, as before
    ax[0].plot([0.0, 1.0], [0.0, 1.0])
    path = save_figure(fig, tmp_path / "two.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fixed_margins_place_the_panels_without_a_layout_engine() -> None:
    """margins [in] -> the panels' edges at those distances from the figure's (2 x 2 panels of
    3 x 2 in: a 6 x 4 in figure; left 1, right 0.5, gap 0.5 -> panel width (6 - 2)/2 = 2 in)."""
    fig, axes = rp.new_figure(2, 2, width=3.0, height=2.0,
                              margins={"left": 1.0, "right": 0.5, "bottom": 0.6, "top": 0.4,
                                       "wspace": 0.5, "hspace": 0.4})
    assert fig.get_layout_engine() is None and tuple(fig.get_size_inches()) == (6.0, 4.0)
    w, h = fig.get_size_inches()
    inches = [[(b.x0 * w, b.x1 * w, b.y0 * h, b.y1 * h) for b in (a.get_position() for a in row)]
              for row in axes]                       # positions are fractions of the figure
    assert inches[1][0][0] == pytest.approx(1.0) and inches[1][1][1] == pytest.approx(5.5)
    assert inches[1][0][2] == pytest.approx(0.6) and inches[0][0][3] == pytest.approx(3.6)
    assert inches[0][1][0] - inches[0][0][1] == pytest.approx(0.5)      # wspace
    assert inches[0][0][2] - inches[1][0][3] == pytest.approx(0.4)      # hspace
    assert inches[0][0][1] - inches[0][0][0] == pytest.approx(2.0)
    with pytest.raises(ParameterError, match="leave no room for the panels of a 5.5 x 3.8 in"):
        rp.new_figure(margins={"left": 3.0, "right": 3.0})


def _below_axes(fig, legend, ax):
    fig.draw_without_rendering()   # runs the constrained layout
    return legend.get_window_extent().y1 <= ax.get_window_extent().y0 + 1


def test_outside_legends_sit_below_the_axes():
    """Issue 14 item 9: legends of the conventions figures and of the R_e schedule are off the
    data (below the axes), not drawn over the curves."""
    import numpy as np

    import regenopt as ro
    from regenopt import plotting as rp
    from regenopt.resistance import OperatingMix, schedule_resistance
    from regenopt.resistance_plots import plot_schedule

    v = np.linspace(1.0, 40.0, 10)
    series = [rp.Series(v * k, f"curve {k}", linestyle="good" if k % 2 else "average")
              for k in (1, 2, 3, 4)]
    fig, ax = rp.speed_sweep_figure(v, series, quantity=("power", "W"), legend_loc="outside")
    assert ax.get_legend() is None and len(fig.legends) == 1
    assert _below_axes(fig, fig.legends[0], ax)

    mix = OperatingMix.speed_histogram("C", [10.0, 20.0, 30.0], [1, 1, 1], share="time")
    sched = schedule_resistance(ro.get_vehicle("zuo2013-midsize"),
                                ro.get_transducer("ref-ballscrew"), mix, n_grid=15)
    fig = plot_schedule(sched)
    for ax in fig.axes:
        if ax.get_legend() is not None:
            assert _below_axes(fig, ax.get_legend(), ax)


def test_sparse_ticks_round_numbers_fewer() -> None:
    """sparse_ticks: at most nbins intervals of a 1-2-2.5-5 step on a linear axis (0-7 with
    5 bins: 7/5 = 1.4 rounds up to steps of 2, where matplotlib's default puts steps of 1 on
    this 5.5 in axis), minor ticks at 2 and 5 of each decade of a log axis."""
    fig, ax = rp.new_figure(margins={"left": 0.8, "right": 0.2, "bottom": 0.5, "top": 0.2})
    ax.plot([0.0, 7.0], [1.0, 100.0])
    ax.set_xlim(0.0, 7.0)
    ax.set_yscale("log")
    ax.set_ylim(1.0, 100.0)
    shown = lambda axis: [x for x in axis.get_majorticklocs() if 0.0 <= x <= 7.0]  # noqa: E731
    default = shown(ax.xaxis)
    rp.sparse_ticks(ax, 5)
    assert shown(ax.xaxis) == pytest.approx([0.0, 2.0, 4.0, 6.0])
    assert default == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    minor = [y for y in ax.yaxis.get_minorticklocs() if 1.0 < y < 100.0]
    assert minor == pytest.approx([2.0, 5.0, 20.0, 50.0])
    assert ax.yaxis.get_majorticklocs()[1:4] == pytest.approx([1.0, 10.0, 100.0])


@pytest.fixture(scope="module")
def small_front():
    from regenopt.optimize import get_problem, solve_front
    from regenopt.optimize.plots import nominal_passive_reference

    problem = get_problem("zuo2013-regen")
    return solve_front(problem, points=6).nondominated(), nominal_passive_reference(problem)


def test_front_figures_reuse_gives_the_files_of_new_figures(small_front, tmp_path) -> None:
    """The 2-D fronts drawn into one reused figure (save_front_figures draws them one after
    the other into the first one's axes) are byte for byte the files of a new figure each;
    and no linear axis of the front figures has more than 8 major ticks (sparse_ticks; the
    default locator made up to 11, about 1.5 ms each)."""
    from regenopt.optimize import plots

    front, reference = small_front
    names = plots.front_figure_names(front)
    pairs = [n for n in names if n.startswith("front_") and n.count("__") == 1]
    assert len(pairs) == 3
    plots.save_front_figures(front, tmp_path / "together", reference=reference, only=pairs)
    for name in pairs:
        plots.save_front_figures(front, tmp_path / name, reference=reference, only=[name])
        assert (tmp_path / "together" / f"{name}.png").read_bytes() \
            == (tmp_path / name / f"{name}.png").read_bytes(), name
    figures = []
    original = plots._save_png           # what writes each PNG figure

    def keep(fig, path, **kwargs):
        figures.append(fig)
        return original(fig, path, **kwargs)

    plots._save_png, saved = keep, plots._save_png
    try:
        plots.save_front_figures(front, tmp_path / "all", reference=reference,
                                 only=[n for n in names if n not in pairs])
    finally:
        plots._save_png = saved
    assert len(figures) == len(names) - len(pairs) == 5
    for fig in figures:
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", ax.yaxis)):
                if axis.get_scale() == "linear":
                    assert len(axis.get_majorticklocs()) <= 8


def test_split_figures_balances_and_keeps_order(small_front) -> None:
    from regenopt.errors import ParameterError
    from regenopt.optimize import plots

    front, reference = small_front
    names = plots.front_figure_names(front)
    groups = plots.split_figures(names, 2)
    assert sorted(sum(groups, [])) == sorted(names)
    assert all(g == sorted(g, key=names.index) for g in groups)
    from regenopt.optimize._display import _FIGURE_COST

    cost = [sum(_FIGURE_COST.get(n, 1.0) for n in g) for g in groups]
    assert max(cost) - min(cost) <= 1.0        # within one 2-D front of each other
    assert plots.split_figures(names, 1) == [names]
    with pytest.raises(ParameterError, match="only: no figure 'front_4d' for this front"):
        plots.save_front_figures(front, "unused", only=["front_4d"])


def test_split_figures_two_groups_is_the_best_split(monkeypatch) -> None:
    """Two groups: the split whose costlier group costs least, where taking the costliest
    first to the lighter group does not find it: costs 3, 3, 2, 2, 2 split 3 + 3 | 2 + 2 + 2
    (6 each; greedily 3 + 2 + 2 | 3 + 2 = 7 | 5). More groups: greedily."""
    from regenopt.optimize import _display

    monkeypatch.setattr(_display, "_FIGURE_COST", {"a": 3.0, "b": 3.0, "c": 2.0, "d": 2.0,
                                                    "e": 2.0})
    names = ["c", "a", "d", "b", "e"]
    assert _display.split_figures(names, 2) == [["c", "d", "e"], ["a", "b"]]
    assert _display.split_figures(names, 3) == [["a", "e"], ["b"], ["c", "d"]]   # 5 | 3 | 4
    assert _display.split_figures(["a"], 2) == [["a"], []]


def test_figures_drawn_into_blanks_made_in_advance_are_the_same_files(small_front,
                                                                       tmp_path) -> None:
    """save_front_figures(..., blanks=prepare_front_figures(...)) with the blanks made before
    the front (as regenopt pareto's figure process does while the command solves) writes
    byte for byte the files of figures made while drawing, and takes every blank; blanks of
    other objectives are passed over."""
    from regenopt.optimize import plots

    front, reference = small_front
    plain = plots.save_front_figures(front, tmp_path / "plain", reference=reference)
    blanks = plots.prepare_front_figures(list(front.objective_names),
                                         list(front.variable_names))
    made = sum(len(v) for v in blanks._made.values())
    assert made == 6        # the 2-D fronts (one figure), 3-D, matrix, parallel, design, rates
    drawn = plots.save_front_figures(front, tmp_path / "blanks", reference=reference,
                                     blanks=blanks)
    assert [p.name for p in drawn] == [p.name for p in plain] and len(drawn) == 8
    for p, q in zip(plain, drawn):
        assert p.read_bytes() == q.read_bytes(), p.name
    assert sum(len(v) for v in blanks._made.values()) == 0
    other = plots.prepare_front_figures(list(front.objective_names[:2]), ["R_e"])
    again = plots.save_front_figures(front, tmp_path / "other", reference=reference,
                                     blanks=other)
    for p, q in zip(plain, again):
        assert p.read_bytes() == q.read_bytes(), p.name
    # only the figures that match a blank took it (the tradeoff rates: one layout)
    assert sum(len(v) for v in other._made.values()) == 3
