"""Figure helpers shared by studies and commands (matplotlib, no ``pyplot``).

Every figure is a :class:`matplotlib.figure.Figure` made without :mod:`matplotlib.pyplot`: the
library never selects or switches the user's backend, and its figures are not registered with
pyplot (nothing to close; a user's ``plt.show()`` is unaffected). ``Figure.savefig`` renders
without a backend; in Jupyter, after ``%matplotlib inline``, a figure is shown when it is the
last expression of a cell or passed to ``display(fig)``.

Use :func:`new_figure` for a consistent style, :func:`label_axis` for "quantity [unit]" labels,
:func:`add_speed_axis` / :func:`add_mph_axis` for a secondary speed axis, and
:func:`regenopt.io.save_figure` to write.

Reusable figures (every study draws through these, so all figures look alike):

* :func:`speed_sweep_figure` -- an index against vehicle speed (mph, km/h or m/s), with the
  seed paper's line styles: dashed = good road, solid = average road (:data:`LINESTYLES`);
* :func:`sensitivity_figure` -- indices normalised to their nominal value against a parameter
  ratio;
* :func:`frequency_response_figure` -- gain magnitudes against frequency [Hz];
* :func:`shade_claim` -- a shaded box showing a published statement (x range, y range).

Each curve is a :class:`Series`: y values, a legend label, a line style and a colour. The
functions only draw: they never compute a physical quantity.

Examples
--------
>>> fig, ax = new_figure()
>>> label_axis(ax, x=("speed", "m/s"), y=("RMS stroke", "mm"))
>>> ax.get_xlabel()
'speed [m/s]'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import matplotlib
import matplotlib.ticker
from matplotlib.figure import Figure
import numpy as np

from .errors import ParameterError
from .units import KMH, MPH

__all__ = [
    "STYLE",
    "LINESTYLES",
    "SPEED_UNITS",
    "Series",
    "new_figure",
    "label_axis",
    "sparse_ticks",
    "add_mph_axis",
    "add_speed_axis",
    "speed_in",
    "speed_sweep_figure",
    "sensitivity_figure",
    "frequency_response_figure",
    "shade_claim",
]

#: rcParams applied to every regenopt figure.
STYLE: dict[str, Any] = {
    "figure.dpi": 110,
    "savefig.dpi": 150,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 10,
    "legend.frameon": False,
    "lines.linewidth": 1.6,
}

#: Line styles of the seed paper: dashed = good road, solid = average road.
LINESTYLES = {"good": "--", "average": "-"}

#: One unit of each speed unit in [m/s] (factors from :mod:`regenopt.units`).
SPEED_UNITS: dict[str, float] = {"m/s": 1.0, "km/h": KMH, "mph": MPH}


@dataclass(frozen=True)
class Series:
    """One curve of a figure.

    Parameters
    ----------
    y : array_like
        Values (complex values are drawn as their magnitude by
        :func:`frequency_response_figure`).
    label : str
        Legend entry.
    linestyle : str, optional
        A key of :data:`LINESTYLES` (``"good"``, ``"average"``) or a matplotlib line style.
    color : str, optional
        Matplotlib colour, default black (the seed's figures are black and white).
    linewidth : float, optional
        Default: the style's line width.
    marker : str, optional
        Matplotlib marker, default none.
    """

    y: Any
    label: str
    linestyle: str = "-"
    color: str = "k"
    linewidth: float | None = None
    marker: str = ""

    def style(self) -> dict[str, Any]:
        """Keyword arguments for ``Axes.plot``."""
        kw: dict[str, Any] = {"linestyle": LINESTYLES.get(self.linestyle, self.linestyle),
                              "color": self.color, "label": self.label}
        if self.linewidth is not None:
            kw["linewidth"] = self.linewidth
        if self.marker:
            kw["marker"] = self.marker
            kw["markersize"] = 3.5
        return kw


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 5.5, height: float = 3.8,
               margins: dict[str, float] | None = None, **kwargs: Any) -> tuple[Any, Any]:
    """A figure and axes in the regenopt style.

    Parameters
    ----------
    nrows, ncols : int
        Panels.
    width, height : float
        Size of one panel [in]; the figure is ``width * ncols`` by ``height * nrows``.
    margins : dict of str to float, optional
        Fixed space [in]: ``left``, ``right``, ``bottom``, ``top`` around the panels and
        ``wspace``, ``hspace`` between them (a missing key is 0). The figure then has no
        layout engine and is drawn once when saved. Without it (default) matplotlib's
        constrained layout places the panels: it measures every text first, a second draw.
    **kwargs
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ``sharey``, ...).

    Returns
    -------
    (matplotlib.figure.Figure, Axes or array of Axes)
        A figure not managed by pyplot (write it with :func:`regenopt.io.save_figure`).
    """
    w, h = width * ncols, height * nrows
    with matplotlib.rc_context(STYLE):
        if margins is None:
            fig = Figure(figsize=(w, h), layout="constrained")
        else:
            m = {"left": 0.0, "right": 0.0, "bottom": 0.0, "top": 0.0, "wspace": 0.0,
                 "hspace": 0.0, **margins}
            panel_w = (w - m["left"] - m["right"] - (ncols - 1) * m["wspace"]) / ncols
            panel_h = (h - m["bottom"] - m["top"] - (nrows - 1) * m["hspace"]) / nrows
            if panel_w <= 0 or panel_h <= 0:
                raise ParameterError(f"margins {margins} leave no room for the panels of a "
                                     f"{w:g} x {h:g} in figure")
            fig = Figure(figsize=(w, h))
            kwargs["gridspec_kw"] = {
                "left": m["left"] / w, "right": 1 - m["right"] / w,
                "bottom": m["bottom"] / h, "top": 1 - m["top"] / h,
                "wspace": m["wspace"] / panel_w, "hspace": m["hspace"] / panel_h,
                **kwargs.get("gridspec_kw", {})}
        ax = fig.subplots(nrows, ncols, **kwargs)
    for a in (ax.flat if hasattr(ax, "flat") else [ax]):
        a.grid(True, alpha=0.3)
        a.spines["top"].set_visible(False)
        a.spines["right"].set_visible(False)
    return fig, ax


def label_axis(ax: Any, *, x: tuple[str, str] | None = None,
               y: tuple[str, str] | None = None) -> None:
    """Label axes as ``quantity [unit]``; unit ``"-"`` means dimensionless."""
    if x is not None:
        ax.set_xlabel(f"{x[0]} [{x[1]}]" if x[1] else x[0])
    if y is not None:
        ax.set_ylabel(f"{y[0]} [{y[1]}]" if y[1] else y[0])


#: The steps of matplotlib's default tick locator (``AutoLocator``): ticks at multiples of
#: 1, 2, 2.5 or 5 times a power of ten.
_TICK_STEPS = (1.0, 2.0, 2.5, 5.0, 10.0)


def sparse_ticks(ax: Any, nbins: int = 5, *, minor_subs: tuple[float, ...] = (2.0, 5.0)
                 ) -> None:
    """At most about ``nbins`` intervals between the major ticks of each linear axis of
    ``ax`` (matplotlib's default locator puts up to 9-11 on a 5 in axis), and minor ticks at
    ``minor_subs`` times each power of ten on a log axis (default: 2 and 5, instead of all of
    2-9).

    Every tick is a few artists (two marks, a grid line, two labels: about 1.5 ms each to
    make and draw with Agg), so this is what a figure's drawing time mostly depends on. The
    ticks are the same kind of round numbers (steps 1, 2, 2.5, 5 x 10^k) as the default's;
    only fewer. Axes of a 3-D plot (``zaxis``) are included.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Call it after the scales are set (``set_yscale("log")``).
    nbins : int
        Most intervals between major ticks on a linear axis.
    minor_subs : tuple of float
        Minor tick positions within a decade of a log axis.
    """
    from matplotlib.ticker import LogLocator, MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, getattr(ax, "zaxis", None)):
        if axis is None:
            continue
        if axis.get_scale() == "linear":
            axis.set_major_locator(MaxNLocator(nbins, steps=list(_TICK_STEPS)))
        elif axis.get_scale() == "log":
            axis.set_minor_locator(LogLocator(subs=minor_subs))


def _speed_unit(unit: str) -> float:
    try:
        return SPEED_UNITS[unit]
    except KeyError:
        raise ParameterError(
            f"speed unit must be one of {', '.join(SPEED_UNITS)}; got {unit!r}"
        ) from None


def speed_in(speed_m_s: Any, unit: str) -> np.ndarray:
    """Speeds [m/s] expressed in ``unit`` ("m/s", "km/h" or "mph")."""
    return np.asarray(speed_m_s, dtype=float) / _speed_unit(unit)


def add_speed_axis(ax: Any, *, base: str = "mph", secondary: str = "m/s") -> Any:
    """Add a top axis in ``secondary`` units to an axis whose x is speed in ``base`` units."""
    factor = _speed_unit(base) / _speed_unit(secondary)
    secax = ax.secondary_xaxis("top", functions=(lambda v: v * factor, lambda v: v / factor))
    secax.set_xlabel(f"speed [{secondary}]")
    return secax


def add_mph_axis(ax: Any, *, base: str = "m/s") -> Any:
    """Add a top axis in mph to an axis whose x is speed in ``base`` ("m/s" or "km/h")."""
    return add_speed_axis(ax, base=base, secondary="mph")


def _plot_all(ax: Any, x: Any, series: Sequence[Series], *, magnitude: bool = False) -> None:
    for item in series:
        y = np.asarray(item.y)
        ax.plot(x, np.abs(y) if magnitude else y.real if np.iscomplexobj(y) else y,
                **item.style())


def _finish(fig: Any, ax: Any, title: str | None, note: str | None, legend_loc: str) -> None:
    if title:
        ax.set_title(title, fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    if handles and legend_loc == "outside":  # below the axes: never over a curve
        fig.legend(handles, labels, loc="outside lower center", ncol=1, fontsize=8)
    elif handles:
        ax.legend(loc=legend_loc, fontsize=8.5)
    if note:  # below the x label, so it never hides a curve
        ax.annotate(note, xy=(1.0, 0.0), xycoords="axes fraction", xytext=(0, -34),
                    textcoords="offset points", ha="right", va="top", fontsize=7.5,
                    color="0.35", annotation_clip=False)


def speed_sweep_figure(
    speed_m_s: Any,
    series: Sequence[Series],
    *,
    quantity: tuple[str, str],
    speed_unit: str = "mph",
    secondary_unit: str | None = "m/s",
    title: str | None = None,
    note: str | None = None,
    xlim: tuple[float, float] | None = None,
    legend_loc: str = "upper left",
) -> tuple[Any, Any]:
    """An index against vehicle speed.

    Parameters
    ----------
    speed_m_s : array_like
        Speeds [m/s]; drawn in ``speed_unit``.
    series : sequence of Series
        One curve each; use ``linestyle="good"``/``"average"`` for the seed's road styles.
    quantity : (str, str)
        Name and unit of the y axis.
    speed_unit : {"mph", "km/h", "m/s"}
        Unit of the bottom axis.
    secondary_unit : str or None
        Unit of a top speed axis (None: no top axis).
    title, note : str, optional
        Axes title; small grey text in the lower right corner (e.g. the road convention).
    xlim : (float, float), optional
        Speed range in ``speed_unit``; default from 0 to the largest speed.

    Returns
    -------
    (Figure, Axes)

    Examples
    --------
    >>> fig, ax = speed_sweep_figure([10.0, 20.0], [Series([1.0, 2.0], "good", "good")],
    ...                              quantity=("power", "W"))
    >>> ax.get_xlabel(), ax.lines[0].get_linestyle()
    ('speed [mph]', '--')
    """
    x = speed_in(speed_m_s, speed_unit)
    fig, ax = new_figure()
    _plot_all(ax, x, series)
    ax.set_xlim(*(xlim if xlim is not None else (0.0, float(np.max(x)))))
    ax.set_ylim(bottom=0.0)
    label_axis(ax, x=("speed", speed_unit), y=quantity)
    if secondary_unit:
        add_speed_axis(ax, base=speed_unit, secondary=secondary_unit)
    _finish(fig, ax, title, note, legend_loc)
    return fig, ax


def sensitivity_figure(
    ratios: Any,
    series: Sequence[Series],
    *,
    parameter: str,
    logx: bool = False,
    title: str | None = None,
    note: str | None = None,
    legend_loc: str = "best",
) -> tuple[Any, Any]:
    """Indices normalised to their nominal value against a parameter ratio.

    Parameters
    ----------
    ratios : array_like
        Parameter value / nominal value [-].
    series : sequence of Series
        Normalised indices (index / nominal index) [-].
    parameter : str
        What was varied, e.g. ``"tyre stiffness k1"``; the x label reads
        ``"<parameter> / nominal [-]"``.
    logx : bool
        Logarithmic ratio axis.

    Returns
    -------
    (Figure, Axes)
        Reference lines mark the nominal design (ratio 1, normalised value 1).
    """
    fig, ax = new_figure()
    ax.axvline(1.0, color="0.6", linewidth=0.8, zorder=0)
    ax.axhline(1.0, color="0.6", linewidth=0.8, zorder=0)
    _plot_all(ax, np.asarray(ratios, dtype=float), series)
    if logx:
        ax.set_xscale("log")
    label_axis(ax, x=(f"{parameter} / nominal", "-"), y=("performance / nominal", "-"))
    ax.set_ylim(bottom=0.0)
    _finish(fig, ax, title, note, legend_loc)
    return fig, ax


def frequency_response_figure(
    frequency_hz: Any,
    series: Sequence[Series],
    *,
    quantity: tuple[str, str],
    logx: bool = True,
    logy: bool = False,
    title: str | None = None,
    note: str | None = None,
    legend_loc: str = "upper right",
) -> tuple[Any, Any]:
    """Gain magnitudes against frequency [Hz] (complex ``Series.y`` drawn as ``abs``)."""
    fig, ax = new_figure()
    f = np.asarray(frequency_hz, dtype=float)
    _plot_all(ax, f, series, magnitude=True)
    if logx:
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x:g}"))
    if logy:
        ax.set_yscale("log")
    else:  # room above the peaks for the legend
        top = max(float(np.max(np.abs(np.asarray(s.y)))) for s in series) if series else 1.0
        ax.set_ylim(0.0, 1.3 * top)
    ax.set_xlim(float(f.min()), float(f.max()))
    label_axis(ax, x=("frequency", "Hz"), y=quantity)
    _finish(fig, ax, title, note, legend_loc)
    return fig, ax


def shade_claim(ax: Any, x: tuple[float, float], y: tuple[float, float], label: str, *,
                color: str = "tab:orange", alpha: float = 0.18) -> Any:
    """Shade the box x × y (axis units) and label it: a published statement to compare with."""
    from matplotlib.patches import Rectangle

    patch = Rectangle((x[0], y[0]), x[1] - x[0], y[1] - y[0], facecolor=color, alpha=alpha,
                      edgecolor=color, linewidth=0.8, label=label, zorder=0)
    ax.add_patch(patch)
    return patch
