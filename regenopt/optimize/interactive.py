"""An interactive, self-contained HTML view of a Pareto front (plotly, optional).

:func:`front_figure` builds the plotly figure (a plain dictionary) of a front: for three
objectives a rotatable 3-D view and the three pairwise projections, for two objectives the
front itself; the points are coloured by the last objective, the anchors, the knee and a
reference design (e.g. the nominal passive car,
:func:`regenopt.optimize.plots.nominal_passive_reference`) are marked on every view, and
hovering a point shows its design and every index (labels and units from the index
registry). :func:`save_front_html` writes it as one HTML file with
plotly.js embedded (no network needed to open it), through :func:`plotly.io.to_html` alone: the
figure is never turned into plotly's graph objects, whose classes cost about 0.1 s to load.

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
from ._display import _VARIABLE_DISPLAY, ReferencePoint, _label, _short

__all__ = ["INSTALL_HINT", "plotly_available", "front_figure", "save_front_html"]

#: One line telling what gives ``front.html`` when plotly is missing.
INSTALL_HINT = ('front.html (interactive front) not written: plotly is not installed; '
                'pip install "regenopt[interactive]" gives it')

_KNEE = dict(color="red", line=dict(color="black", width=1.5))
_PASSIVE = dict(color="black")
#: plotly's "Viridis" colour scale (``plotly.colors.sequential.Viridis`` at equal steps), as
#: the figure dictionary carries it.
_VIRIDIS = [[k / 9, c] for k, c in enumerate(
    ["#440154", "#482878", "#3e4989", "#31688e", "#26828e", "#1f9e89", "#35b779", "#6ece58",
     "#b5de2b", "#fde725"])]


def plotly_available() -> bool:
    """Whether plotly (the ``[interactive]`` extra) can be imported."""
    try:
        import plotly.io  # noqa: F401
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


def _template(name: str) -> dict[str, Any]:
    """A plotly template as the dict plotly ships it (``package_data/templates/<name>.json``),
    read without the graph-object classes ``plotly.io.templates`` would load (cached)."""
    if name not in _TEMPLATES:
        import json

        import plotly

        path = Path(plotly.__file__).parent / "package_data" / "templates" / f"{name}.json"
        _TEMPLATES[name] = json.loads(path.read_text(encoding="utf-8"))
    return _TEMPLATES[name]


_TEMPLATES: dict[str, dict[str, Any]] = {}


def _domains(n: int, spacing: float) -> list[list[float]]:
    """The ``n`` domains [0, 1] of a row (or column) of cells ``spacing`` apart, in the order of
    :func:`plotly.subplots.make_subplots` (cell 1 first, left to right)."""
    size = (1.0 - spacing * (n - 1)) / n
    return [[k * (size + spacing), k * (size + spacing) + size] for k in range(n)]


def _grid(rows: int, cols: int, horizontal: float, vertical: float,
          scene: bool) -> tuple[dict[str, Any], list[tuple[str, str, list[float], list[float]]]]:
    """The layout of a grid of cells as ``make_subplots`` builds it: the first cell a 3-D
    scene when ``scene``, the others 2-D axes ``x``/``y``, ``x2``/``y2``, ... row by row from
    the top. Returns the layout entries and, per 2-D cell, (x axis, y axis, x domain,
    y domain)."""
    xs, ys = _domains(cols, horizontal), _domains(rows, vertical)[::-1]   # row 1 on top
    layout: dict[str, Any] = {}
    cells = []
    k = 0
    for r in range(rows):
        for c in range(cols):
            if scene and r == 0 and c == 0:
                layout["scene"] = {"domain": {"x": xs[c], "y": ys[r]}}
                continue
            k += 1
            suffix = "" if k == 1 else str(k)
            layout[f"xaxis{suffix}"] = {"anchor": f"y{suffix}", "domain": xs[c]}
            layout[f"yaxis{suffix}"] = {"anchor": f"x{suffix}", "domain": ys[r]}
            cells.append((f"x{suffix}", f"y{suffix}", xs[c], ys[r]))
    return layout, cells


def _title(text: str, x: list[float], y: list[float]) -> dict[str, Any]:
    """A subplot title as ``make_subplots(subplot_titles=...)`` writes it: centred above the
    cell with domains ``x``, ``y``."""
    return {"font": {"size": 16}, "showarrow": False, "text": text,
            "x": (x[0] + x[1]) / 2, "xanchor": "center", "xref": "paper", "y": y[1],
            "yanchor": "bottom", "yref": "paper"}


def front_figure(front: Front, *, highlight: FrontPoint | None = None,
                 reference: ReferencePoint | None = None, title: str | None = None
                 ) -> dict[str, Any]:
    """An interactive figure of a front, as a plotly figure dictionary.

    The figure is the plain ``{"data": [...], "layout": {...}}`` that plotly.js draws (what
    ``plotly.graph_objects.Figure.to_dict()`` gives): :func:`save_front_html` writes it with
    :func:`plotly.io.to_html` without building plotly's graph objects (their classes take
    about 0.1 s to load); ``plotly.graph_objects.Figure(fig)`` turns it into one (validated)
    for further editing.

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
    dict
        ``data``: the traces; ``layout``: three objectives a 3-D scene (first cell) and the
        pairwise projections (1, 2), (1, 3), (2, 3); two objectives one 2-D view (the cells
        of :func:`plotly.subplots.make_subplots`). Traces: ``front`` (coloured by the last
        objective, its unit on the colour bar), ``anchors``, ``knee`` and the reference, each
        once in the legend (clicking an entry toggles it in every view). The template
        ``plotly_white`` is included in the layout.

    Raises
    ------
    ImportError
        If plotly is not installed (the message says ``pip install "regenopt[interactive]"``).
    ParameterError
        If the front has fewer than 2 objectives or no points.
    """
    if not plotly_available():
        raise ImportError(INSTALL_HINT)
    from ..errors import ParameterError

    names = list(front.objective_names)
    if len(names) < 2:
        raise ParameterError(f"an interactive front needs at least 2 objectives; this front "
                             f"has {len(names)}")
    if not len(front):
        raise ParameterError("an interactive front needs at least one point; this front has none")
    V = {k: [float(p.indices[k]) for p in front.points] for k in names}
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
    if three:
        layout, cells = _grid(2, 2, 0.12, 0.12, scene=True)
        scene = layout["scene"]["domain"]
        titles = ["3-D front"] + [f"{_short(names[j], front)[0]} vs {_short(names[i], front)[0]}"
                                  for i, j in pairs]
        layout["annotations"] = [_title(titles[0], scene["x"], scene["y"])] + [
            _title(t, cx, cy) for t, (_, _, cx, cy) in zip(titles[1:], cells)]
    else:
        cols = min(3, len(pairs))
        rows = -(-len(pairs) // cols)
        layout, cells = _grid(rows, cols, 0.12, 0.3 / rows, scene=False)
    template = "%{text}<extra></extra>"
    front_name = f"front ({front.method}, {len(front)} points)"
    marker = dict(color=V[color_key], colorscale=_VIRIDIS, size=6, showscale=True,
                  colorbar=dict(title=dict(text=axis[color_key], side="right"), len=0.45,
                                y=0.78 if three else 0.5))
    data: list[dict[str, Any]] = []

    def pick(values: list[float], where: list[int]) -> list[float]:
        return [values[i] for i in where]

    if three:
        x, y, z = (V[k] for k in names)
        data.append(dict(type="scatter3d", scene="scene", x=x, y=y, z=z, mode="markers",
                         name=front_name, legendgroup="front", text=hover,
                         hovertemplate=template, marker={**marker, "size": 4}))
        if anchors:
            data.append(dict(type="scatter3d", scene="scene", x=pick(x, anchors),
                             y=pick(y, anchors), z=pick(z, anchors), mode="markers",
                             name="anchors", legendgroup="anchors",
                             text=[hover[i] for i in anchors], hovertemplate=template,
                             marker=dict(symbol="square-open", size=9, color="black")))
        for label, ind, text, style, group in marks:
            data.append(dict(type="scatter3d", scene="scene", x=[ind[names[0]]],
                             y=[ind[names[1]]], z=[ind[names[2]]], mode="markers",
                             name=label, legendgroup=group, text=[text], hovertemplate=template,
                             marker=dict(symbol="diamond" if group == "knee" else "x", size=11,
                                         **style)))
        for key, k in zip(("xaxis", "yaxis", "zaxis"), names):
            layout["scene"][key] = {"title": {"text": axis[k]}}
    for n, ((i, j), (xa, ya, _, _)) in enumerate(zip(pairs, cells)):
        first = n == 0 and not three
        xk, yk = names[i], names[j]
        data.append(dict(type="scatter", xaxis=xa, yaxis=ya, x=V[xk], y=V[yk], mode="markers",
                         name=front_name, legendgroup="front", showlegend=first, text=hover,
                         hovertemplate=template, marker={**marker, "showscale": first}))
        if anchors:
            data.append(dict(type="scatter", xaxis=xa, yaxis=ya, x=pick(V[xk], anchors),
                             y=pick(V[yk], anchors), mode="markers", name="anchors",
                             legendgroup="anchors", showlegend=first,
                             text=[hover[a] for a in anchors], hovertemplate=template,
                             marker=dict(symbol="square-open", size=12, color="black",
                                         line=dict(width=1.5))))
        for label, ind, text, style, group in marks:
            data.append(dict(type="scatter", xaxis=xa, yaxis=ya, x=[ind[xk]], y=[ind[yk]],
                             mode="markers", name=label, legendgroup=group, showlegend=first,
                             text=[text], hovertemplate=template,
                             marker=dict(symbol="star" if group == "knee" else "x", size=16,
                                         **style)))
        layout[f"xaxis{xa[1:]}"]["title"] = {"text": axis[xk]}
        layout[f"yaxis{ya[1:]}"]["title"] = {"text": axis[yk]}
    problem = front.problem.get("name", "") if isinstance(front.problem, dict) else ""
    layout.update(
        title=dict(text=title or f"Pareto front {problem} ({front.method}, {len(front)} "
                                 f"points; hover a point for its design and indices)"),
        height=900 if three else 600, width=1200 if three else 900,
        legend=dict(orientation="h", yanchor="bottom", y=1.04, xanchor="left", x=0.0),
        hoverlabel=dict(font=dict(size=11)), template=_template("plotly_white"),
        margin=dict(t=110),
    )
    return {"data": data, "layout": layout}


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
    import plotly.io

    html = plotly.io.to_html(fig, validate=False, include_plotlyjs=True, full_html=True,
                             div_id="regenopt-front",
                             config={"responsive": True, "displaylogo": False})
    return write_text(path, html)
