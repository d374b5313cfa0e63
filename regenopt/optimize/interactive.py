"""An interactive, self-contained HTML view of a Pareto front (plotly, optional).

:func:`front_figure` builds a :class:`plotly.graph_objects.Figure` of a front: for three
objectives a rotatable 3-D view and the three pairwise projections, for two objectives the
front itself; the points are coloured by the last objective, the anchors, the knee and a
reference design (e.g. the nominal passive car, :func:`regenopt.optimize.plots.nominal_passive_reference`)
are marked on every view, and hovering a point shows its design and every index (labels and
units from the index registry). :func:`save_front_html` writes it as one HTML file with
plotly.js embedded (no network needed to open it).

plotly is the optional extra ``[interactive]`` (``pip install "regenopt[interactive]"``);
:func:`plotly_available` says whether it is installed, and without it :func:`front_figure`
raises :class:`ImportError` with that hint (:data:`INSTALL_HINT`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..io import write_text
from .front import Front, FrontPoint
from .plots import _VARIABLE_DISPLAY, ReferencePoint, _label, _short

__all__ = ["INSTALL_HINT", "plotly_available", "front_figure", "save_front_html"]

#: One line telling what gives ``front.html`` when plotly is missing.
INSTALL_HINT = ('front.html (interactive front) not written: plotly is not installed; '
                'pip install "regenopt[interactive]" gives it')

_KNEE = dict(color="red", line=dict(color="black", width=1.5))
_PASSIVE = dict(color="black")


def plotly_available() -> bool:
    """Whether plotly (the ``[interactive]`` extra) can be imported."""
    try:
        import plotly.graph_objects  # noqa: F401
    except ImportError:
        return False
    return True


def _fmt(value: float | None) -> str:
    return "-" if value is None or not np.isfinite(value) else f"{value:.5g}"


def _design_lines(front: Front, design: dict[str, float]) -> list[str]:
    """The design variables of a point in display units (mm, kN/m, as the PNG figures)."""
    lines = []
    for name in front.variable_names:
        if name not in design:
            continue
        bounds = next((v for v in front.problem.get("variables", []) if v["name"] == name), {})
        label, unit, factor = _VARIABLE_DISPLAY.get(name.split(".")[-1],
                                                    (name, bounds.get("unit", ""), 1.0))
        if "." in name:
            label = f"{name.split('.')[0]} {label}"
        lines.append(f"{label} = {_fmt(design[name] * factor)} {unit}")
    return lines


def _index_lines(front: Front, indices: dict[str, Any]) -> list[str]:
    """Every index of a point: registry label, value and unit."""
    lines = []
    for key, value in indices.items():
        try:
            name, unit = _label(key, front)
        except Exception:  # an index the registry does not know: its flat name
            name, unit = key, ""
        lines.append(f"{name} = {_fmt(None if value is None else float(value))} {unit}".rstrip())
    return lines


def _hover(front: Front, title: str, design: dict[str, float] | None,
           indices: dict[str, Any]) -> str:
    lines = [f"<b>{title}</b>"]
    if design:
        lines += ["<i>design</i>"] + _design_lines(front, design)
    lines += ["<i>indices</i>"] + _index_lines(front, indices)
    return "<br>".join(lines)


def front_figure(front: Front, *, highlight: FrontPoint | None = None,
                 reference: ReferencePoint | None = None, title: str | None = None) -> Any:
    """An interactive figure of a front.

    Parameters
    ----------
    front : Front
        Its feasible points (failed subproblems are never drawn); 2 or more objectives.
    highlight : FrontPoint, optional
        A point to mark, e.g. the knee (``front.knee()``).
    reference : ReferencePoint, optional
        A design drawn for comparison, e.g. the nominal passive car.
    title : str, optional
        Figure title (default: problem name, method and number of points).

    Returns
    -------
    plotly.graph_objects.Figure
        Three objectives: a 3-D scene (first cell) and the pairwise projections (1, 2),
        (1, 3), (2, 3); two objectives: one 2-D view. Traces: ``front`` (coloured by the last
        objective, its unit on the colour bar), ``anchors``, ``knee`` and the reference, each
        once in the legend (clicking an entry toggles it in every view).

    Raises
    ------
    ImportError
        If plotly is not installed (the message says ``pip install "regenopt[interactive]"``).
    ParameterError
        If the front has fewer than 2 objectives or no points.
    """
    try:
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    from ..errors import ParameterError

    names = list(front.objective_names)
    if len(names) < 2:
        raise ParameterError(f"an interactive front needs at least 2 objectives; this front "
                             f"has {len(names)}")
    if not len(front):
        raise ParameterError("an interactive front needs at least one point; this front has none")
    V = {k: np.array([p.indices[k] for p in front.points], dtype=float) for k in names}
    axis = {k: "{} [{}]".format(*_short(k, front)) for k in names}
    color_key = names[-1]
    hover = [_hover(front, f"{p.label} ({p.status})", p.design, p.indices) for p in front.points]
    anchors = [i for i, p in enumerate(front.points) if p.label.startswith("anchor")]
    marks: list[tuple[str, dict[str, float], str, dict[str, Any], str]] = []
    if highlight is not None:
        marks.append(("knee", highlight.indices,
                      _hover(front, "knee", highlight.design, highlight.indices),
                      _KNEE, "knee"))
    if reference is not None:
        marks.append((reference.label, dict(reference.indices),
                      _hover(front, reference.label, None, dict(reference.indices)),
                      _PASSIVE, "reference"))

    pairs = [(i, j) for i in range(len(names)) for j in range(i + 1, len(names))]
    three = len(names) == 3
    cells: list[tuple[int, int]] = []
    if three:
        fig = make_subplots(rows=2, cols=2,
                            specs=[[{"type": "scene"}, {"type": "xy"}],
                                   [{"type": "xy"}, {"type": "xy"}]],
                            horizontal_spacing=0.12, vertical_spacing=0.12,
                            subplot_titles=["3-D front"] + [f"{_short(names[j], front)[0]} vs "
                                                            f"{_short(names[i], front)[0]}"
                                                            for i, j in pairs])
        cells = [(1, 2), (2, 1), (2, 2)]
    else:
        cols = min(3, len(pairs))
        rows = -(-len(pairs) // cols)
        fig = make_subplots(rows=rows, cols=cols, horizontal_spacing=0.12)
        cells = [(1 + n // cols, 1 + n % cols) for n in range(len(pairs))]
    template = "%{text}<extra></extra>"
    front_name = f"front ({front.method}, {len(front)} points)"
    marker = dict(color=V[color_key], colorscale="Viridis", size=6, showscale=True,
                  colorbar=dict(title=dict(text=axis[color_key], side="right"), len=0.45,
                                y=0.78 if three else 0.5))

    if three:
        x, y, z = (V[k] for k in names)
        fig.add_trace(go.Scatter3d(x=x, y=y, z=z, mode="markers", name=front_name,
                                   legendgroup="front", text=hover, hovertemplate=template,
                                   marker={**marker, "size": 4}), row=1, col=1)
        if anchors:
            fig.add_trace(go.Scatter3d(
                x=x[anchors], y=y[anchors], z=z[anchors], mode="markers", name="anchors",
                legendgroup="anchors", text=[hover[i] for i in anchors], hovertemplate=template,
                marker=dict(symbol="square-open", size=9, color="black")), row=1, col=1)
        for label, ind, text, style, group in marks:
            fig.add_trace(go.Scatter3d(
                x=[ind[names[0]]], y=[ind[names[1]]], z=[ind[names[2]]], mode="markers",
                name=label, legendgroup=group, text=[text], hovertemplate=template,
                marker=dict(symbol="diamond" if group == "knee" else "x", size=11, **style)),
                row=1, col=1)
        fig.update_scenes(xaxis_title=axis[names[0]], yaxis_title=axis[names[1]],
                          zaxis_title=axis[names[2]])
    for n, ((i, j), (r, c)) in enumerate(zip(pairs, cells)):
        first = n == 0 and not three
        xk, yk = names[i], names[j]
        fig.add_trace(go.Scatter(
            x=V[xk], y=V[yk], mode="markers", name=front_name, legendgroup="front",
            showlegend=first, text=hover, hovertemplate=template,
            marker={**marker, "showscale": first}), row=r, col=c)
        if anchors:
            fig.add_trace(go.Scatter(
                x=V[xk][anchors], y=V[yk][anchors], mode="markers", name="anchors",
                legendgroup="anchors", showlegend=first, text=[hover[a] for a in anchors],
                hovertemplate=template,
                marker=dict(symbol="square-open", size=12, color="black",
                            line=dict(width=1.5))), row=r, col=c)
        for label, ind, text, style, group in marks:
            fig.add_trace(go.Scatter(
                x=[ind[xk]], y=[ind[yk]], mode="markers", name=label, legendgroup=group,
                showlegend=first, text=[text], hovertemplate=template,
                marker=dict(symbol="star" if group == "knee" else "x", size=16, **style)),
                row=r, col=c)
        fig.update_xaxes(title_text=axis[xk], row=r, col=c)
        fig.update_yaxes(title_text=axis[yk], row=r, col=c)
    problem = front.problem.get("name", "") if isinstance(front.problem, dict) else ""
    fig.update_layout(
        title=dict(text=title or f"Pareto front {problem} ({front.method}, {len(front)} "
                                 f"points; hover a point for its design and indices)"),
        height=900 if three else 600, width=1200 if three else 900,
        legend=dict(orientation="h", yanchor="bottom", y=1.04, xanchor="left", x=0.0),
        hoverlabel=dict(font_size=11), template="plotly_white",
        margin=dict(t=110),
    )
    return fig


def save_front_html(front: Front, path: str | Path, *, highlight: FrontPoint | None = None,
                    reference: ReferencePoint | None = None) -> Path:
    """Write :func:`front_figure` (the knee marked unless ``highlight`` is given) to ``path``
    as one self-contained HTML file (plotly.js embedded: it opens without a network); return
    the path.

    Raises
    ------
    ImportError
        If plotly is not installed (see :data:`INSTALL_HINT`).
    """
    knee = highlight if highlight is not None else (front.knee() if len(front) else None)
    fig = front_figure(front, highlight=knee, reference=reference)
    html = fig.to_html(include_plotlyjs=True, full_html=True, div_id="regenopt-front",
                       config={"responsive": True, "displaylogo": False})
    return write_text(path, html)
