"""Dominance filter, exact hypervolume, knee, nearest point and export of a Front."""

from __future__ import annotations

import csv
import dataclasses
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


# --------------------------------------------------------------------------- front figures
# (issue 14 item 9: scatter matrix, parallel coordinates, the nominal passive car marked)


def _front3():
    """A toy 3-objective front: 6 points, anchors first; R_e on a log scale in [0.1, 10]."""
    rows = [(0.1, 0.8, 0.30, 20.0, "anchor 1"), (1.0, 1.0, 0.25, 60.0, "nbi"),
            (10.0, 1.6, 0.22, 90.0, "anchor 2"), (3.0, 1.2, 0.21, 75.0, "anchor 3"),
            (0.5, 0.9, 0.28, 40.0, "nbi"), (2.0, 1.1, 0.23, 70.0, "nbi")]
    problem = {
        "name": "toy3", "road": {"label": "ISO 8608 class C", "convention": "iso8608"},
        "road_intensity_q": 1e-3, "speed_m_s": 20.0, "weighting": "iso2631",
        "variables": [{"name": "R_e", "lower": 0.1, "upper": 10.0, "log": True, "unit": "Ohm"}],
        "objectives": [{"index": "comfort_weighted_rms_m_s2", "sense": "min"},
                       {"index": "handling_rms", "sense": "min"},
                       {"index": "power_electrical_W", "sense": "max"}],
        "hypervolume_reference": [2.0, 0.5, 0.0],
    }
    pts = tuple(_point({"R_e": r}, {"comfort_weighted_rms_m_s2": c, "handling_rms": h,
                                    "power_electrical_W": p}, label=lab)
                for r, c, h, p, lab in rows)
    return Front(problem=problem, points=pts, method="nbi")



def _reference():
    from regenopt.optimize.plots import ReferencePoint

    return ReferencePoint("nominal passive car (c2 = 1388 N s/m)",
                          {"comfort_weighted_rms_m_s2": 1.13, "handling_rms": 0.226,
                           "power_electrical_W": 0.0})


def test_front_matrix_draws_every_pair_and_marks_knee_and_passive_car():
    from matplotlib.figure import Figure

    from regenopt.optimize.plots import plot_front_matrix

    front, ref = _front3(), _reference()
    knee = front.points[1]
    fig, axes = plot_front_matrix(front, highlight=knee, reference=ref)
    assert isinstance(fig, Figure) and axes.shape == (3, 3)
    names = front.objective_names
    for i in range(3):
        for j in range(3):
            ax = axes[i, j]
            if i == j:      # histogram of objective i: one step outline over 5 bins
                (steps,) = ax.patches
                counts, edges, baseline = steps.get_data()
                values = sorted(p.indices[names[i]] for p in front.points)
                assert list(edges) == pytest.approx(np.linspace(values[0], values[-1], 6))
                assert baseline == 0 and counts.sum() == 6
                continue
            pts, anchors, star, cross = ax.lines
            assert list(pts.get_xdata()) == [p.indices[names[j]] for p in front.points]
            assert list(pts.get_ydata()) == [p.indices[names[i]] for p in front.points]
            assert len(anchors.get_xdata()) == 3
            assert (star.get_xdata()[0], star.get_ydata()[0]) == (knee.indices[names[j]],
                                                                 knee.indices[names[i]])
            assert (cross.get_xdata()[0], cross.get_ydata()[0]) == (ref.indices[names[j]],
                                                                   ref.indices[names[i]])
            assert cross.get_label() == "nominal passive car (c2 = 1388 N s/m)"
    # comfort 0.8, 0.9 | 1.0, 1.1 | 1.2 | - | 1.6 over 5 bins of 0.16 from 0.8 (by hand)
    assert list(axes[0, 0].patches[0].get_data()[0]) == [2, 2, 1, 0, 1]
    assert axes[2, 0].get_xlabel() == "ride comfort [m/s^2]"
    assert axes[2, 0].get_ylabel() == "mean electrical power at the load [W]"  # the registry label
    assert axes[0, 1].get_ylabel() == "ride comfort [m/s^2]"


def test_front_matrix_shares_axes_and_labels_the_outer_ticks_only():
    """The panels of a column share x and draw its tick labels on the bottom row only; the
    projections of a row share y and draw its tick labels on the first of them only; a
    histogram keeps its own count axis, labelled."""
    from regenopt.optimize.plots import plot_front_matrix

    fig, axes = plot_front_matrix(_front3(), highlight=_front3().points[1], reference=_reference())
    fig.draw_without_rendering()

    def labelled(axis):
        return [t.get_text() for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]

    for j in range(3):
        assert all(axes[i, j].get_xlim() == axes[2, j].get_xlim() for i in range(3))
        assert labelled(axes[2, j].xaxis) and not any(labelled(axes[i, j].xaxis) for i in (0, 1))
    for i, first, other in ((0, 1, 2), (1, 0, 2), (2, 0, 1)):
        assert axes[i, other].get_ylim() == axes[i, first].get_ylim()
        assert labelled(axes[i, first].yaxis) and not labelled(axes[i, other].yaxis)
        assert labelled(axes[i, i].yaxis)                     # the counts
        assert axes[i, i].get_ylim() != axes[i, first].get_ylim()
        assert axes[i, i].get_ylim()[0] == 0.0


def test_parallel_coordinates_scale_variables_to_bounds_and_objectives_to_range():
    from regenopt.optimize.plots import plot_parallel_coordinates

    front = _front3()
    fig, ax = plot_parallel_coordinates(front, highlight=front.points[1])
    (polylines,) = ax.collections                  # one polyline per point, in one artist
    segments = polylines.get_segments()
    assert len(segments) == 6 and all(len(s) == 4 for s in segments)
    assert len(ax.lines) == 1 + 4                  # the knee and the 4 axis lines
    knee = ax.lines[0]
    y = np.array([s[:, 1] for s in segments])      # (points, 1 variable + 3 objectives)
    assert all(list(s[:, 0]) == [0, 1, 2, 3] for s in segments)
    # R_e on its log bounds [0.1, 10]: 0.1 -> 0, 1 -> 1/2 (geometric mean), 10 -> 1
    assert y[:3, 0] == pytest.approx([0.0, 0.5, 1.0], abs=1e-12)
    # objectives over their range on the front: comfort 0.8..1.6, handling 0.21..0.30
    assert y[1, 1] == pytest.approx((1.0 - 0.8) / 0.8) and y[3, 2] == pytest.approx(0.0)
    assert y[2, 3] == pytest.approx(1.0) and y[0, 3] == pytest.approx(0.0)
    assert knee.get_label() == "knee" and list(knee.get_ydata()) == pytest.approx(y[1])
    assert [t.get_text() for t in ax.get_xticklabels()] == [
        "load resistance R_e\n[Ohm]", "ride comfort\n[m/s^2]", "road handling\n[-]",
        "mean electrical power at the load\n[W]"]


def test_save_front_figures_writes_matrix_and_parallel_coordinates(tmp_path):
    from regenopt.optimize.plots import save_front_figures

    paths = save_front_figures(_front3(), tmp_path, reference=_reference())
    names = {p.name for p in paths}
    assert {"front_3d.png", "front_matrix.png", "parallel_coordinates.png",
            "front_comfort_weighted_rms_m_s2__handling_rms.png"} <= names
    for p in paths:
        assert p.read_bytes()[:4] == b"\x89PNG"


def test_front_figures_have_fixed_margins_and_plain_log_ticks(tmp_path, monkeypatch):
    """Issue 15 item 3: every front figure is saved with no layout engine (one draw, no
    constrained-layout pass), and log axes are labelled 0.1, 1, 10 (the decades of R_e's
    bounds [0.1, 10]) in plain text, not mathtext."""
    from pathlib import Path

    import regenopt.optimize.plots as plots

    saved = []
    original = plots._save_png           # what writes each PNG figure

    def record(fig, path, **kwargs):
        saved.append((fig, Path(path).name))
        return original(fig, path, **kwargs)

    monkeypatch.setattr(plots, "_save_png", record)
    plots.save_front_figures(_front3(), tmp_path, reference=_reference())
    assert len(saved) == 3 + 2 + 2 and all(f.get_layout_engine() is None for f, _ in saved)
    fig = dict((name, f) for f, name in saved)["design_along_front.png"]
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    labels = [t.get_text() for t in ax.get_yticklabels()
              if t.get_text() and 0.1 <= t.get_position()[1] <= 10]
    assert labels == ["0.1", "1", "10"]
    assert not any("$" in t.get_text() for t in ax.get_yticklabels(minor=True))


def test_front_2d_and_3d_mark_the_reference():
    from regenopt.optimize.plots import plot_front_2d, plot_front_3d

    front, ref = _front3(), _reference()
    _, ax = plot_front_2d(front, "comfort_weighted_rms_m_s2", "handling_rms", reference=ref)
    cross = [ln for ln in ax.lines if ln.get_label() == ref.label]
    assert len(cross) == 1 and cross[0].get_xdata()[0] == 1.13
    fig3, ax3 = plot_front_3d(front, reference=ref)
    assert ref.label in [t.get_text() for t in fig3.legends[0].get_texts()]


def _display_bbox(artist, fig):
    fig.draw_without_rendering()  # the constrained layout done, as when saved
    return artist.get_window_extent()


def test_front_2d_colour_bar_label_fits_and_legend_clears_the_points():
    """The colour-bar label of a coloured 2-D front lies inside the figure (the full
    registry label of comfort was longer than the bar and clipped); the legend is above the
    axes, so no marker of the front lies under it."""
    from regenopt.optimize.plots import plot_front_2d

    front = _front3()
    fig, ax = plot_front_2d(front, "handling_rms", "power_electrical_W",
                            color="comfort_weighted_rms_m_s2", highlight=front.points[1],
                            reference=_reference())
    bar_ax = fig.axes[1]
    label = bar_ax.yaxis.label
    assert label.get_text() == "ride comfort [m/s^2]"
    box, page = _display_bbox(label, fig), fig.bbox
    assert page.y0 <= box.y0 and box.y1 <= page.y1 and box.x1 <= page.x1
    legend = fig.legends[0]
    lbox = _display_bbox(legend, fig)
    xy = ax.transData.transform(np.column_stack(
        [[p.indices["handling_rms"] for p in front.points],
         [p.indices["power_electrical_W"] for p in front.points]]))
    inside = ((xy[:, 0] >= lbox.x0) & (xy[:, 0] <= lbox.x1)
              & (xy[:, 1] >= lbox.y0) & (xy[:, 1] <= lbox.y1))
    assert not inside.any() and lbox.y0 >= _display_bbox(ax, fig).y1 - 1.0


def test_front_3d_draws_the_knee_and_reference_over_the_points():
    """The 3-D view draws in the order added (no depth sort), the front first and the knee,
    the anchors and the reference after it with a higher zorder: the knee can no longer hide
    behind front points."""
    from regenopt.optimize.plots import plot_front_3d

    front = _front3()
    knee = front.points[1]
    fig, ax = plot_front_3d(front, highlight=knee, reference=_reference())
    assert ax.computed_zorder is False
    by_label = {c.get_label(): c for c in ax.collections}
    front_z = by_label[f"front ({front.method}, {len(front)} points)"].get_zorder()
    assert by_label["knee"].get_zorder() > front_z
    assert by_label[_reference().label].get_zorder() > front_z
    x, y, z = by_label["knee"]._offsets3d
    assert (x[0], y[0], z[0]) == tuple(knee.indices[k] for k in front.objective_names)
    assert fig.legends and not ax.get_legend()


def test_bound_figure_labels_and_the_force_limited_bound():
    """Without a passive damper the actuator absorbs the same mean power at every point of
    the bound (all the road puts in): it is said once in the legend title, not on every
    label; a force-limited bound is drawn under the bound as a wide band with its points."""
    import regenopt as ro
    from regenopt import lmi

    plant = lmi.active_plant(ro.get_vehicle("zuo2013-midsize"), ro.Road.iso8608_class("C"),
                             ro.mph(60), damping=0.0)
    weights = lmi.weight_sweep(4, handling_ratio=(1e-2, 30.0), stroke=1e-3, force=1e-3)
    bound = lmi.active_front(plant, weights)
    absorbed = np.array([d.actuator_power_absorbed_W for d in bound])
    assert np.ptp(absorbed) <= 1e-3 * np.max(np.abs(absorbed))     # the premise
    limited = lmi.active_front(plant, [dataclasses.replace(w, force=0.0) for w in weights],
                               force_rms_max=500.0)
    fig = lmi.bound_figure(bound, limited={"RMS force <= 500 N": limited}, annotate_every=1)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.texts]
    assert len(labels) == 4 and all(t.endswith(" N") and "W" not in t for t in labels)
    title = ax.get_legend().get_title().get_text()
    assert f"= {-absorbed[0]:+.0f} W at every point" in title
    band = next(ln for ln in ax.lines if ln.get_label() == "RMS force <= 500 N")
    main = next(ln for ln in ax.lines if ln.get_label().startswith("H2-optimal"))
    assert band.get_linewidth() > 2 * main.get_linewidth() and band.get_marker() == "o"
    assert band.get_zorder() < main.get_zorder()


def test_nominal_passive_reference_matches_the_closed_form():
    """The passive car of zuo2013-regen (seed car, c2 = 1388 N s/m, class C at 60 mph, white
    road velocity): handling and stroke from the closed form of regenopt.analytic; a viscous
    damper harvests no electrical power."""
    from regenopt.analytic import ideal_quarter_car
    from regenopt.optimize import get_problem
    from regenopt.optimize.plots import nominal_passive_reference

    problem = get_problem("zuo2013-regen")
    ref = nominal_passive_reference(problem)
    closed = ideal_quarter_car(problem.vehicle, 1388.0, problem.road.intensity(problem.speed))
    assert ref.indices["handling_rms"] == pytest.approx(closed["handling_rms"], rel=1e-9)
    assert ref.indices["stroke_rms_m"] == pytest.approx(closed["stroke_rms_m"], rel=1e-9)
    assert ref.indices["power_electrical_W"] == 0.0
    assert ref.label == "nominal passive car (c2 = 1388 N s/m)"
    with pytest.raises(ro.ParameterError, match="damping must be a positive finite number"):
        nominal_passive_reference(problem, damping=-1.0)


def test_png_writer_round_trips_through_pillow():
    """The PNG of ``_png_bytes`` decodes (by Pillow, an independent reader) to the very
    pixels given, with the resolution given and matplotlib's Software text."""
    import io

    from PIL import Image

    from regenopt.optimize.plots import _png_bytes

    rng = np.random.default_rng(7)
    rgba = rng.integers(0, 256, size=(13, 21, 4), dtype=np.uint8)
    rgba[5:9] = 255                                   # a white band: the rows repeat
    im = Image.open(io.BytesIO(_png_bytes(rgba, 110.0)))
    assert im.mode == "RGBA" and im.size == (21, 13)
    assert np.array_equal(np.asarray(im), rgba)
    assert im.info["dpi"] == pytest.approx((110.0, 110.0), abs=0.01)
    assert im.info["Software"].startswith("Matplotlib version")


def test_saved_front_figures_have_the_pixels_of_savefig(tmp_path):
    """Each PNG of save_front_figures decodes to the pixels ``Figure.savefig`` writes for the
    same figure, at its dpi; with ``savefig.dpi`` set, at that dpi (matplotlib's settings
    apply)."""
    import io

    import matplotlib
    from PIL import Image

    from regenopt.optimize import plots

    front, ref = _front3(), _reference()
    names = ("comfort_weighted_rms_m_s2", "handling_rms")

    def savefig_pixels(**kwargs):
        fig, _ = plots.plot_front_2d(front, *names, color="power_electrical_W",
                                     highlight=front.points[1], reference=ref)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", **kwargs)
        return np.asarray(Image.open(buf))

    for dpi, folder in ((None, tmp_path / "a"), (55, tmp_path / "b")):
        with matplotlib.rc_context({} if dpi is None else {"savefig.dpi": dpi}):
            (path,) = plots.save_front_figures(front, folder, reference=ref,
                                               only=["front_{}__{}".format(*names)])
            expected = savefig_pixels()
        got = Image.open(path)
        assert got.info["dpi"] == pytest.approx((dpi or 110,) * 2, abs=0.01)
        assert np.array_equal(np.asarray(got), expected)
    assert expected.shape[:2] == (209, 302)           # 5.5 x 3.8 in at 55 dpi
