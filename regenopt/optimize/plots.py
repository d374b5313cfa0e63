"""Figures of a Pareto front: 2-D fronts, a 3-D front, a scatter matrix of the objectives,
parallel coordinates of the designs, design variables and trade-off rates.

Every function takes a :class:`~regenopt.optimize.front.Front` (its feasible points only —
failed subproblems are never drawn) and returns ``(fig, ax)`` with a
:class:`matplotlib.figure.Figure` outside pyplot; write with :func:`regenopt.io.save_figure`.
The figures have fixed margins (no layout engine): saving one draws it once, which is what
keeps ``regenopt pareto`` quick (the constrained layout measured every text in a draw of its
own first).
The front figures can mark a :class:`ReferencePoint`, e.g. the nominal passive car
(:func:`nominal_passive_reference`: the problem's vehicle with c2 = 1388 N s/m).
Making the blank figures (axes, colour bars' axes, tick objects) is about a fifth of the
drawing: :func:`prepare_front_figures` makes them before the front exists (``regenopt
pareto``'s figure process, while the command solves) and :func:`save_front_figures`
(``blanks=``) draws into them; the files are the same. Most of the rest is text (about 1 ms
a tick label with matplotlib 3.11's text layout), hence few texts: sparse ticks, and the
scatter matrix's tick labels on its outer panels only. :func:`save_front_figures` writes the
PNGs itself from the canvas ``savefig`` draws (:func:`_png_bytes`: one PNG filter for all rows
instead of Pillow's trial of five per row, half its encoding time; the same pixels).

Examples
--------
>>> from regenopt.optimize import get_problem, solve_front
>>> from regenopt.optimize.plots import plot_front_2d
>>> front = solve_front(get_problem("zuo2013-regen"), points=6).nondominated()
>>> fig, ax = plot_front_2d(front, "comfort_weighted_rms_m_s2", "power_electrical_W")
>>> ax.get_xlabel()
'ride comfort: weighted RMS body acceleration [m/s^2]'
"""

from __future__ import annotations

from contextvars import ContextVar
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from matplotlib.ticker import LogFormatterSciNotation

from ..io import save_figure
from ..plotting import label_axis, new_figure, sparse_ticks
from ._display import (NOMINAL_PASSIVE_DAMPING, ReferencePoint, _VARIABLE_DISPLAY, _label,
                       _short, front_figure_names, nominal_passive_reference, split_figures)
from .front import Front, FrontPoint

__all__ = [
    "NOMINAL_PASSIVE_DAMPING",
    "ReferencePoint",
    "nominal_passive_reference",
    "plot_front_2d",
    "plot_front_3d",
    "plot_front_matrix",
    "plot_parallel_coordinates",
    "plot_design_along_front",
    "plot_tradeoff_rates",
    "save_front_figures",
    "FigureBlanks",
    "prepare_front_figures",
    "front_figure_names",
    "split_figures",
]


#: Fixed space around the panels [in] (:func:`regenopt.plotting.new_figure`): room for the
#: tick labels and axis labels, a figure legend above (two rows of 8 pt) and a colour bar.
_MARGINS = {"left": 0.8, "right": 0.2, "bottom": 0.5, "top": 0.15}
_LEGEND_ABOVE = 0.55
_COLOURBAR = 1.15


#: The label of a colour bar's axes (what ``Figure.colorbar(..., ax=...)`` gives them).
_COLOURBAR_LABEL = "<colorbar>"


def _png_bytes(rgba: np.ndarray, dpi: float) -> bytes:
    """An 8-bit RGBA PNG of the ``(height, width, 4)`` image ``rgba``, with the resolution
    ``dpi`` [1/in] (a ``pHYs`` chunk, as Pillow writes it) and matplotlib's ``Software`` text.

    Every row is filtered by PNG's "up" filter (each byte minus the byte above) and the whole
    compressed by zlib at level 3; Pillow, which ``Figure.savefig`` uses, tries all five
    filters on every row, which takes most of its time on these figures (large areas of one
    colour). The pixels are the same; the file about as large.
    """
    import struct
    import zlib

    import matplotlib

    height, width, _ = rgba.shape
    rows = rgba.reshape(height, 4 * width)
    filtered = np.empty((height, 4 * width + 1), dtype=np.uint8)
    filtered[:, 0] = 2                                    # filter type "up" on every row
    filtered[0, 1:] = rows[0]                             # (above the first row: zeros)
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # modulo 256

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data)))

    per_metre = int(dpi / 0.0254 + 0.5)
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    return b"".join((b"\x89PNG\r\n\x1a\n",
                     chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)),
                     chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
                     chunk(b"tEXt", b"Software\0" + software.encode("latin-1")),
                     chunk(b"IDAT", zlib.compress(filtered.tobytes(), 3)),
                     chunk(b"IEND", b"")))


def _save_png(fig: Any, path: Path) -> Path:
    """``fig`` to the PNG file ``path``, the pixels ``fig.savefig(path)`` writes (drawn by
    it: matplotlib's ``savefig.*`` settings apply) encoded by :func:`_png_bytes`; written
    whole or not at all. With a tight bounding box (``savefig.bbox``) it is ``savefig``."""
    import io

    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ..io import _atomic

    if matplotlib.rcParams["savefig.bbox"] is not None:
        return save_figure(fig, path)
    dpi = matplotlib.rcParams["savefig.dpi"]
    dpi = fig.dpi if dpi == "figure" else float(dpi)
    canvas = FigureCanvasAgg(fig)                 # the canvas of savefig(format="png")
    raw = io.BytesIO()
    fig.savefig(raw, format="rgba", dpi=dpi)
    size = (int(canvas.renderer.height), int(canvas.renderer.width), 4)   # of that drawing
    data = _png_bytes(np.frombuffer(raw.getbuffer(), dtype=np.uint8).reshape(size), dpi)
    return _atomic(path, lambda tmp: tmp.write_bytes(data))


def _colourbar_axes(fig: Any, ax: Any) -> Any:
    """The axes of a colour bar beside ``ax`` in the right margin of a fixed-margin figure
    (:data:`_COLOURBAR` of it): 0.12 in from the axes, 0.14 in wide, as tall as the axes."""
    box = ax.get_position()
    width, _ = fig.get_size_inches()
    return fig.add_axes((box.x1 + 0.12 / width, box.y0, 0.14 / width, box.height),
                        label=_COLOURBAR_LABEL)


def _colourbar(fig: Any, mappable: Any, ax: Any) -> Any:
    """A colour bar beside ``ax`` (:func:`_colourbar_axes`): in the axes the blank figure
    made for it (the figure's second axes, with its tick objects), else in new axes."""
    cax = fig.axes[1] if len(fig.axes) > 1 else _colourbar_axes(fig, ax)
    return _sparse_bar(fig.colorbar(mappable, cax=cax))


def _sparse_bar(bar: Any) -> Any:
    """``bar`` (a colour bar) with the ticks of :func:`regenopt.plotting.sparse_ticks`."""
    from matplotlib.ticker import MaxNLocator

    from ..plotting import _TICK_STEPS

    bar.locator = MaxNLocator(5, steps=list(_TICK_STEPS))
    return bar


class _PlainLogFormatter(LogFormatterSciNotation):
    """matplotlib's log-axis labels (the same ticks labelled) as plain numbers: 0.1, 1, 10."""

    def __call__(self, x: float, pos: int | None = None) -> str:
        return f"{x:g}" if super().__call__(x, pos) else ""


def _plain_log_ticks(axis: Any) -> None:
    """Tick labels of a log ``axis`` as plain numbers (0.1, 1, 10, ...) rather than the
    mathtext powers of ten of matplotlib's default: the same ticks, without the mathtext
    parser (about 40 ms to build, then ~30 ms a figure)."""
    axis.set_major_formatter(_PlainLogFormatter())
    axis.set_minor_formatter(_PlainLogFormatter(labelOnlyBase=False))


class FigureBlanks:
    """Blank front figures made in advance (:func:`prepare_front_figures`), which
    :func:`save_front_figures` (``blanks=``) takes instead of making them.

    Each is the figure its plot function makes before it draws (the same function makes
    it, with the axes of its colour bar if it has one), with the first major ticks of each
    axis already made (on a colour bar's long axis only; about 1.3 ms each; the draw
    makes and uses as many as its locator gives, and makes them the same way), so the files
    are the same. A figure the front needs and no blank matches (other objectives or
    variables) is made as usual; a blank is used once.
    """

    def __init__(self) -> None:
        self._made: dict[tuple[Any, ...], list[tuple[Any, Any]]] = {}

    def add(self, maker: Any, *args: Any, ticks: int = 7) -> None:
        """Make ``maker(*args)`` (a blank figure of this module) with ``ticks`` major ticks
        on each axis."""
        fig, axes = maker(*args)
        for ax in fig.axes:
            # a colour bar's ticks are on its long axis only (the short one has none)
            bar = ax.get_label() == _COLOURBAR_LABEL
            for axis in (ax.yaxis,) if bar else (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", None)):
                if axis is not None:
                    axis.get_major_ticks(ticks)
        self._made.setdefault((maker.__name__, *args), []).append((fig, axes))

    def take(self, maker: Any, *args: Any) -> tuple[Any, Any] | None:
        """A blank of ``maker(*args)``, or None."""
        made = self._made.get((maker.__name__, *args))
        return made.pop() if made else None


#: The blanks :func:`save_front_figures` draws into (its ``blanks``, while it runs).
_BLANKS: ContextVar[FigureBlanks | None] = ContextVar("regenopt_figure_blanks", default=None)


def _made(maker: Any, *args: Any) -> tuple[Any, Any]:
    """``maker(*args)``: a blank figure, made now or taken from :data:`_BLANKS`."""
    blanks = _BLANKS.get()
    made = blanks.take(maker, *args) if blanks is not None else None
    return made if made is not None else maker(*args)


def prepare_front_figures(objectives: Sequence[str], variables: Sequence[str]
                          ) -> FigureBlanks:
    """The blank figures :func:`save_front_figures` draws a front of these ``objectives``
    and design ``variables`` (their names) into, made before the front exists: e.g. by
    ``regenopt pareto``'s figure process while the command solves.

    Returns
    -------
    FigureBlanks
        One blank of each figure (the 2-D fronts share one).
    """
    blanks = FigureBlanks()
    n = len(objectives)
    blanks.add(_front_2d_figure, n == 3)
    if n == 3:
        blanks.add(_front_3d_figure)
        blanks.add(_front_matrix_figure, n, ticks=6)
    blanks.add(_parallel_figure, len(variables) + n)
    blanks.add(_design_figure, len(variables))
    blanks.add(_tradeoff_figure)
    return blanks


def _values(front: Front, index: str) -> np.ndarray:
    return np.array([p.indices[index] for p in front.points], dtype=float)


def _mark(ax: Any, point: FrontPoint | None, x: str, y: str, label: str) -> None:
    if point is not None:
        ax.plot([point.indices[x]], [point.indices[y]], marker="*", ms=13, ls="none",
                color="tab:red", label=label)


def _mark_reference(ax: Any, reference: ReferencePoint | None, x: str, y: str) -> None:
    if reference is not None:
        ax.plot([reference.indices[x]], [reference.indices[y]], marker="X", ms=9, ls="none",
                color="0.15", label=reference.label)


def plot_front_2d(front: Front, x: str, y: str, *, color: str | None = None,
                  highlight: FrontPoint | None = None, ax: Any = None,
                  reference: ReferencePoint | None = None) -> tuple[Any, Any]:
    """Scatter of index ``y`` against index ``x`` over the front, optionally coloured by a
    third index, with one point (e.g. the knee) highlighted and a reference design (e.g.
    :func:`nominal_passive_reference`) marked."""
    own = ax is None
    if own:
        fig, ax = _made(_front_2d_figure, color is not None)
    else:
        fig = ax.figure
    _draw_front_2d(fig, ax, own, front, x, y, color, highlight, reference)
    return fig, ax


def _front_2d_figure(colour_bar: bool) -> tuple[Any, Any]:
    """The blank figure of :func:`plot_front_2d` (its own; the legend above, a colour bar
    on the right if ``colour_bar``)."""
    margins = {**_MARGINS, "top": _LEGEND_ABOVE}
    if colour_bar:
        margins["right"] = _COLOURBAR
    fig, ax = new_figure(margins=margins)
    if colour_bar:
        _colourbar_axes(fig, ax)
    return fig, ax


def _draw_front_2d(fig: Any, ax: Any, own: bool, front: Front, x: str, y: str,
                   color: str | None, highlight: FrontPoint | None,
                   reference: ReferencePoint | None) -> None:
    """The artists of :func:`plot_front_2d` (``own``: the figure is its own, with the colour
    bar in the right margin and the legend above)."""
    X, Y = _values(front, x), _values(front, y)
    if color is not None:
        sc = ax.scatter(X, Y, c=_values(front, color), cmap="viridis", s=18,
                        label=f"front ({front.method}, {len(front)} points)")
        bar = _colourbar(fig, sc, ax) if own else fig.colorbar(sc, ax=ax)
        # the short label (the registry label before ':'): the full one is longer than the bar
        bar.set_label("{} [{}]".format(*_short(color, front)))
    else:
        ax.plot(X, Y, "o", ms=4, label=f"front ({front.method}, {len(front)} points)")
    anchors = [p for p in front.points if p.label.startswith("anchor")]
    if anchors:
        ax.plot([p.indices[x] for p in anchors], [p.indices[y] for p in anchors], "s",
                mfc="none", ms=9, color="k", label="anchors")
    _mark(ax, highlight, x, y, "knee")
    _mark_reference(ax, reference, x, y)
    label_axis(ax, x=_label(x, front), y=_label(y, front))
    if own:  # above the axes (in the top margin), never over the points
        sparse_ticks(ax)
        fig.legend(loc="upper center", ncols=2, fontsize=8)
    else:
        ax.legend(loc="best")


def _redraw_front_2d(fig: Any, ax: Any, front: Front, x: str, y: str, color: str | None,
                     highlight: FrontPoint | None, reference: ReferencePoint | None) -> None:
    """Another pair of objectives into a figure of :func:`plot_front_2d` (its own figure):
    the points, marks, colour bar and legend replaced, the figure and its axes kept, with
    their tick objects (about half of what drawing a new figure costs). The file saved is
    the one a new figure gives."""
    for other in fig.axes:
        if other is not ax:      # the colour bar (while its points are still there)
            other.remove()
    for artist in [*ax.collections, *ax.lines]:
        artist.remove()
    for legend in list(fig.legends):
        legend.remove()
    ax.relim()                   # no data limits left: the new points set them
    ax.set_prop_cycle(None)
    _draw_front_2d(fig, ax, True, front, x, y, color, highlight, reference)


def plot_front_3d(front: Front, *, highlight: FrontPoint | None = None,
                  reference: ReferencePoint | None = None) -> tuple[Any, Any]:
    """The three-objective front in 3-D, coloured by the third objective, with the knee
    (``highlight``) and a reference design marked."""
    names = front.objective_names
    if len(names) != 3:
        from ..errors import ParameterError

        raise ParameterError(f"a 3-D front needs 3 objectives; this front has {len(names)}")
    fig, ax = _made(_front_3d_figure)
    V = [_values(front, k) for k in names]
    # draw in the order added (the marks last, on top), not by depth: the knee and the
    # reference must never hide behind front points
    ax.computed_zorder = False
    sc = ax.scatter(V[0], V[1], V[2], c=V[2], cmap="viridis", s=16, zorder=1,
                    label=f"front ({front.method}, {len(front)} points)")
    anchors = [p for p in front.points if p.label.startswith("anchor")]
    if anchors:
        ax.scatter(*([p.indices[k] for p in anchors] for k in names), marker="s", s=70,
                   facecolors="none", edgecolors="k", depthshade=False, zorder=2,
                   label="anchors")
    if highlight is not None:
        ax.scatter([highlight.indices[names[0]]], [highlight.indices[names[1]]],
                   [highlight.indices[names[2]]], marker="*", s=260, color="tab:red",
                   edgecolors="k", linewidths=0.8, depthshade=False, zorder=3, label="knee")
    if reference is not None:
        ax.scatter(*([reference.indices[k]] for k in names), marker="X", s=90, color="0.15",
                   depthshade=False, zorder=3, label=reference.label)
    for setter, k in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), names):
        setter("{} [{}]".format(*_short(k, front)))
    sparse_ticks(ax)
    # into the colour bar's axes made with the figure (what ``colorbar(ax=ax)`` makes)
    bar = _sparse_bar(fig.colorbar(sc, cax=fig.axes[1], orientation="vertical",
                                   ticklocation="right"))
    bar.set_label("{} [{}]".format(*_short(names[2], front)))
    fig.legend(loc="upper center", ncols=2, fontsize=8)
    return fig, ax


def _front_3d_figure() -> tuple[Any, Any]:
    """The blank figure of :func:`plot_front_3d`."""
    import matplotlib
    from matplotlib.colorbar import make_axes_gridspec
    from matplotlib.figure import Figure

    from ..plotting import STYLE

    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(6.5, 5.4))
        ax = fig.add_subplot(projection="3d")
        fig.subplots_adjust(left=0.0, right=0.92, top=0.98, bottom=0.02)  # the legend above
    # the colour bar's axes, as ``fig.colorbar(..., ax=ax, shrink=0.6, pad=0.12)`` makes them
    # (room taken from the 3-D axes' grid cell; no grid)
    cax, _ = make_axes_gridspec(ax, shrink=0.6, pad=0.12)
    cax.grid(visible=False, which="both", axis="both")
    fig.sca(ax)
    return fig, ax


def plot_front_matrix(front: Front, *, highlight: FrontPoint | None = None,
                      reference: ReferencePoint | None = None) -> tuple[Any, Any]:
    """Scatter matrix of the objectives: every pair as a 2-D projection of the front.

    Panel (i, j) draws objective i against objective j (rows share y, columns share x); the
    diagonal panels are histograms of each objective over the front's points. Anchors, the
    knee (``highlight``) and a reference design are marked on every projection; on the
    diagonal the knee and the reference are vertical lines.

    Returns
    -------
    (matplotlib.figure.Figure, ndarray of Axes)
        The axes in an ``(n, n)`` array, ``n`` the number of objectives (at least 2).
    """
    names = front.objective_names
    n = len(names)
    if n < 2:
        from ..errors import ParameterError

        raise ParameterError(f"a scatter matrix needs at least 2 objectives; this front has {n}")
    fig, axes = _made(_front_matrix_figure, n)
    V = {k: _values(front, k) for k in names}
    anchors = [p for p in front.points if p.label.startswith("anchor")]
    for i, yk in enumerate(names):
        for j, xk in enumerate(names):
            ax = axes[i, j]
            if i == j:      # one filled step outline, not a bar patch per bin
                counts, edges = np.histogram(V[xk], bins=max(5, min(20, len(front) // 3)))
                ax.stairs(counts, edges, baseline=0.0, fill=True, color="C0", alpha=0.7,
                          label=f"front ({front.method}, {len(front)} points)")
                if highlight is not None:
                    _vline(ax, highlight.indices[xk], color="tab:red", lw=1.4, label="knee")
                if reference is not None:
                    _vline(ax, reference.indices[xk], color="0.15", ls="--", lw=1.2,
                           label=reference.label)
            else:
                ax.plot(V[xk], V[yk], "o", ms=3, color="C0",
                        label=f"front ({front.method}, {len(front)} points)")
                if anchors:
                    ax.plot([p.indices[xk] for p in anchors], [p.indices[yk] for p in anchors],
                            "s", mfc="none", ms=7, color="k", label="anchors")
                _mark(ax, highlight, xk, yk, "knee")
                _mark_reference(ax, reference, xk, yk)
            if i == n - 1:
                label_axis(ax, x=_short(xk, front))
            if j == 0:
                label_axis(ax, y=_short(yk, front) if i else ("points", ""))
            if i == 0 and j == 1:           # the first row's y is an objective from panel 2 on
                label_axis(ax, y=_short(yk, front))
            sparse_ticks(ax, 4)
    handles, labels = axes[0, 1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncols=min(4, len(labels)))
    return fig, axes


def _vline(ax: Any, x: float, **style: Any) -> None:
    """A vertical line at ``x`` over the height of ``ax``: the line ``ax.axvline`` draws,
    without its look at the axes' x limits (which, with shared axes, autoscales the whole
    column for each line)."""
    ax.plot([x, x], [0.0, 1.0], transform=ax.get_xaxis_transform(which="grid"), **style)


def _front_matrix_figure(n: int) -> tuple[Any, Any]:
    """The blank figure of :func:`plot_front_matrix` for ``n`` objectives: the panels of a
    column share x (tick labels on the bottom row only), the projections of a row share y
    (tick labels on the first of them only; each histogram keeps its own count axis)."""
    fig, axes = new_figure(n, n, width=2.7, height=2.5, squeeze=False, sharex="col",
                           margins={"left": 0.8, "right": 0.4, "bottom": 0.5, "top": 0.45,
                                    "wspace": 0.75, "hspace": 0.35})
    for i in range(n):
        first, *others = [axes[i, j] for j in range(n) if j != i]
        for ax in others:
            ax.sharey(first)
            ax.yaxis.set_tick_params(which="both", labelleft=False)
    return fig, axes


def plot_parallel_coordinates(front: Front, *, highlight: FrontPoint | None = None
                              ) -> tuple[Any, Any]:
    """Parallel coordinates of the front: each design variable and each objective is a
    vertical axis, each front point a polyline, coloured by the first objective.

    Variables are scaled to their bounds (logarithmically for a log variable), objectives to
    their range over the front; the end values of each axis are written at its ends, in the
    display units of :func:`plot_design_along_front` (mm, kN/m) and the index registry.
    The knee (``highlight``) is drawn thick in red.

    Returns
    -------
    (matplotlib.figure.Figure, Axes)
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    columns: list[tuple[str, str, np.ndarray, float, float, bool]] = []
    for name in front.variable_names:
        b = next(v for v in front.problem["variables"] if v["name"] == name)
        label, unit, factor = _VARIABLE_DISPLAY.get(name.split(".")[-1],
                                                    (name, b["unit"], 1.0))
        if "." in name:
            label = f"{name.split('.')[0]} {label}"
        values = np.array([p.design[name] for p in front.points], dtype=float) * factor
        columns.append((label, unit, values, b["lower"] * factor, b["upper"] * factor,
                        bool(b["log"])))
    for k in front.objective_names:
        values = _values(front, k)
        columns.append((*_short(k, front), values, float(values.min()), float(values.max()), False))

    def scaled(c: tuple[str, str, np.ndarray, float, float, bool], v: np.ndarray) -> np.ndarray:
        _, _, _, lo, hi, log = c
        f = np.log if log else (lambda a: a)
        span = f(hi) - f(lo)
        return (f(v) - f(lo)) / span if span > 0 else np.full_like(v, 0.5, dtype=float)

    fig, ax = _made(_parallel_figure, len(columns))
    Y = np.array([scaled(c, c[2]) for c in columns])            # (columns, points)
    x = np.arange(len(columns))
    first = _values(front, front.objective_names[0])
    norm = Normalize(float(first.min()), float(first.max()))
    cmap = matplotlib.colormaps["viridis"]
    # one collection of polylines (a point each), not one Line2D per point
    ax.add_collection(LineCollection([np.column_stack([x, Y[:, p]]) for p in range(Y.shape[1])],
                                     colors=cmap(norm(first)), linewidths=0.9, alpha=0.8))
    if highlight is not None:
        k = next((i for i, p in enumerate(front.points) if p.design == highlight.design), None)
        if k is not None:
            ax.plot(x, Y[:, k], color="tab:red", lw=2.4, label="knee")
            fig.legend(loc="upper center")
    for xi, c in zip(x, columns):
        ax.axvline(xi, color="0.3", lw=0.8)
        for yv, v in ((0.0, c[3]), (1.0, c[4])):
            ax.annotate(f"{v:.4g}", (xi, yv), xytext=(0, -11 if yv == 0 else 4),
                        textcoords="offset points", ha="center", fontsize=7)
    ax.set_xticks(x, [f"{c[0]}\n[{c[1]}]" for c in columns], fontsize=8)
    ax.set_ylim(-0.08, 1.08)
    ax.set_yticks([0.0, 1.0], ["lower", "upper"])
    ax.grid(False)
    bar = _colourbar(fig, ScalarMappable(norm=norm, cmap=cmap), ax)
    name, unit = _label(front.objective_names[0], front)
    bar.set_label(f"{name.split(':')[0]} [{unit}]")
    return fig, ax


def _parallel_figure(columns: int) -> tuple[Any, Any]:
    """The blank figure of :func:`plot_parallel_coordinates` with ``columns`` axes (and its
    colour bar's)."""
    fig, ax = new_figure(width=max(5.5, 1.5 * columns), height=4.2,
                         margins={**_MARGINS, "left": 0.65, "top": 0.45, "right": _COLOURBAR})
    _colourbar_axes(fig, ax)
    return fig, ax


def plot_design_along_front(front: Front, along: str | None = None) -> tuple[Any, Any]:
    """Each design variable against one objective (default: the first) over the front."""
    along = along or front.objective_names[0]
    names = front.variable_names
    fig, axes = _made(_design_figure, len(names))
    X = _values(front, along)
    order = np.argsort(X)
    for ax, name in zip(axes, names):
        bounds = next(v for v in front.problem["variables"] if v["name"] == name)
        label, unit, factor = _VARIABLE_DISPLAY.get(name, (name, bounds["unit"], 1.0))
        values = np.array([p.design[name] for p in front.points]) * factor
        ax.plot(X[order], values[order], "o", ms=3, label=label)
        for b in (bounds["lower"], bounds["upper"]):
            ax.axhline(b * factor, color="0.6", lw=0.8, ls=":")
        if bounds["log"]:
            ax.set_yscale("log")
            _plain_log_ticks(ax.yaxis)
        label_axis(ax, y=(label, unit))
        sparse_ticks(ax, 4)
        ax.legend(loc="best")
    label_axis(axes[-1], x=_label(along, front))
    return fig, axes


def _design_figure(variables: int) -> tuple[Any, Any]:
    """The blank figure of :func:`plot_design_along_front` for ``variables`` variables."""
    fig, axes = new_figure(variables, 1, height=2.4, sharex=True,
                           margins={**_MARGINS, "hspace": 0.15})
    return fig, np.atleast_1d(axes)


def plot_tradeoff_rates(front: Front, rate: str | None = None, along: str | None = None
                        ) -> tuple[Any, Any]:
    """A trade-off rate d(a)/d(b) (from the Lagrange multipliers) along the front.

    ``rate`` defaults to the rate of the last objective per unit of the first (for the
    reference problem: W of electrical power per m/s^2 of comfort).
    """
    names = front.objective_names
    rate = rate or f"d({names[-1]})/d({names[0]})"
    along = along or names[0]
    a, b = rate[2:].split(")/d(")
    b = b.rstrip(")")
    pts = [p for p in front.points if p.tradeoff.get(rate) is not None
           and not p.label.startswith("anchor")]
    fig, ax = _made(_tradeoff_figure)
    X = np.array([p.indices[along] for p in pts])
    Y = np.array([p.tradeoff[rate] for p in pts])
    order = np.argsort(X)
    short = lambda k: _label(k, front)[0].split(":")[0]  # noqa: E731
    ax.plot(X[order], Y[order], "o", ms=4,
            label=f"d({short(a)})/d({short(b)}), {front.method} front")
    if len(Y) and np.all(Y > 0):
        ax.set_yscale("log")  # rates span decades along a front
        _plain_log_ticks(ax.yaxis)
    label_axis(ax, x=_label(along, front),
               y=("trade-off rate", f"{_label(a)[1]} per {_label(b)[1]}"))
    sparse_ticks(ax)
    ax.legend(loc="best")
    return fig, ax


def _tradeoff_figure() -> tuple[Any, Any]:
    """The blank figure of :func:`plot_tradeoff_rates`."""
    # the legend (the rate's full name) is about as wide as the figure: a narrower left margin
    return new_figure(margins={**_MARGINS, "left": 0.7, "right": 0.1})


def save_front_figures(front: Front, folder: str | Path, *, fmt: str = "png",
                       reference: ReferencePoint | None = None,
                       only: list[str] | None = None,
                       blanks: FigureBlanks | None = None) -> list[Path]:
    """Write every front figure to ``folder``; return the paths.

    ``front_<x>__<y>`` for each pair of objectives, ``front_3d`` and ``front_matrix`` (scatter
    matrix) for three objectives, ``parallel_coordinates``, ``design_along_front`` and, when
    the points carry trade-off rates, ``tradeoff_rates`` (:func:`front_figure_names`).
    ``reference`` (e.g. :func:`nominal_passive_reference`) is marked on every figure of the
    objectives. ``only``: the names of the figures to write (default all), e.g. one group of
    :func:`split_figures` for one process of several; each figure is the same whichever
    figures are drawn with it. ``blanks``: figures made in advance for this front
    (:func:`prepare_front_figures`), drawn into where they match; the files are the same.
    A PNG has the pixels ``Figure.savefig`` gives (matplotlib's ``savefig.*`` settings
    apply), encoded by :func:`_png_bytes`.
    """
    token = _BLANKS.set(blanks)
    try:
        return _save_front_figures(front, Path(folder), fmt, reference, only)
    finally:
        _BLANKS.reset(token)


def _save_front_figures(front: Front, folder: Path, fmt: str,
                        reference: ReferencePoint | None, only: list[str] | None
                        ) -> list[Path]:
    """The body of :func:`save_front_figures`."""
    names = front.objective_names
    wanted = front_figure_names(front)
    if only is not None:
        unknown = [n for n in only if n not in wanted]
        if unknown:
            from ..errors import ParameterError

            raise ParameterError(f"only: no figure {unknown[0]!r} for this front; figures: "
                                 f"{', '.join(wanted)}")
        wanted = [n for n in wanted if n in only]
    knee = front.knee() if len(front) else None
    paths: list[Path] = []

    def save(fig: Any, name: str) -> None:
        path = folder / f"{name}.{fmt}"
        paths.append(_save_png(fig, path) if fmt == "png" else save_figure(fig, path))

    first: tuple[Any, Any] | None = None   # the 2-D fronts share one figure (same layout)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            name = f"front_{names[i]}__{names[j]}"
            if name in wanted:
                third = next((k for k in names if k not in (names[i], names[j])), None)
                if first is None or third is None:
                    first = plot_front_2d(front, names[i], names[j], color=third,
                                          highlight=knee, reference=reference)
                else:
                    _redraw_front_2d(*first, front, names[i], names[j], third, knee,
                                     reference)
                save(first[0], name)
    draw = {
        "front_3d": lambda: plot_front_3d(front, highlight=knee, reference=reference),
        "front_matrix": lambda: plot_front_matrix(front, highlight=knee, reference=reference),
        "parallel_coordinates": lambda: plot_parallel_coordinates(front, highlight=knee),
        "design_along_front": lambda: plot_design_along_front(front),
        "tradeoff_rates": lambda: plot_tradeoff_rates(front),
    }
    for name, plot in draw.items():
        if name in wanted:
            save(plot()[0], name)
    return paths
