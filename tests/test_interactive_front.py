"""The interactive front (``front.html``, plotly extra ``[interactive]``): hover content,
marks, self-containment, rendering in a real headless browser, and the CLI with and without
plotly."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import pytest

from regenopt.cli import main
from regenopt.indices import label_of, unit_of
from regenopt.optimize import get_problem, solve_front
from regenopt.optimize.interactive import INSTALL_HINT, plotly_available
from regenopt.optimize.plots import nominal_passive_reference

needs_plotly = pytest.mark.skipif(not plotly_available(),
                                  reason='plotly not installed (pip install ".[interactive]")')
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def front_and_problem():
    problem = get_problem("zuo2013-regen")
    return solve_front(problem, points=8).nondominated(), problem


@needs_plotly
def test_figure_views_marks_and_hover(front_and_problem):
    from regenopt.optimize.interactive import front_figure

    import plotly.graph_objects as go

    front, problem = front_and_problem
    knee = front.knee()
    passive = nominal_passive_reference(problem)
    # the figure is a plain dict; plotly's graph objects validate every property of it and
    # give the attribute access below
    fig = go.Figure(front_figure(front, highlight=knee, reference=passive))
    kinds = [t.type for t in fig.data]
    # one 3-D view and three pairwise projections, each with front, anchors, knee, passive car
    assert kinds.count("scatter3d") == 4 and kinds.count("scatter") == 12
    by_name = {}
    for t in fig.data:
        by_name.setdefault(t.name, []).append(t)
    front_traces = by_name[f"front (nbi, {len(front)} points)"]
    assert [len(t.x) for t in front_traces] == [len(front)] * 4
    n_anchors = sum(p.label.startswith("anchor") for p in front.points)
    assert n_anchors == 3 and [len(t.x) for t in by_name["anchors"]] == [3] * 4
    names = front.objective_names
    for t in by_name["knee"]:               # the knee where the front has it, in every view
        assert t.x[0] in [knee.indices[k] for k in names]
    k3d = next(t for t in by_name["knee"] if t.type == "scatter3d")
    assert (k3d.x[0], k3d.y[0], k3d.z[0]) == tuple(knee.indices[k] for k in names)
    assert len(by_name[passive.label]) == 4
    p3d = next(t for t in by_name[passive.label] if t.type == "scatter3d")
    assert p3d.z[0] == passive.indices["power_electrical_W"] == 0.0
    # projections: (comfort, handling), (comfort, power), (handling, power)
    proj = [(t.x[0], t.y[0]) for t in front_traces if t.type == "scatter"]
    p0 = front.points[0].indices
    assert proj == [(p0[names[0]], p0[names[1]]), (p0[names[0]], p0[names[2]]),
                    (p0[names[1]], p0[names[2]])]
    # each legend entry once; hover: the design (display units) and every index, label + unit
    assert sum(bool(t.showlegend is not False) for t in fig.data) == 4
    text = front_traces[0].text[0]
    p = front.points[0]
    assert f"ball-screw lead = {p.design['lead'] * 1e3:.5g} mm" in text
    assert f"spring rate k2 = {p.design['k2'] * 1e-3:.5g} kN/m" in text
    assert f"load resistance R_e = {p.design['R_e']:.5g} Ohm" in text
    for key, value in p.indices.items():
        assert f"{label_of(key)} = " in text, key
        if value is not None:
            assert f"{label_of(key)} = {value:.5g} {unit_of(key)}".rstrip() in text, key
    assert "<b>nominal passive car" in p3d.text[0]


@needs_plotly
def test_two_objectives_single_view():
    from regenopt.optimize.interactive import front_figure

    problem = get_problem("zuo2013-regen")
    front = solve_front(problem, points=8).nondominated()
    two = type(front)(problem={**front.problem,
                               "objectives": front.problem["objectives"][:2]},
                      points=front.points, method=front.method)
    import plotly.graph_objects as go

    fig = go.Figure(front_figure(two))
    assert [t.type for t in fig.data] == ["scatter", "scatter"]  # front and anchors
    assert fig.data[0].marker.showscale is True


@needs_plotly
def test_figure_dict_is_what_make_subplots_builds(front_and_problem):
    """The layout written by hand (cells, axes, subplot titles) equals what plotly's
    make_subplots builds for the same grid (the second method), and the traces refer to
    those axes."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from regenopt.optimize.interactive import _grid, front_figure

    front, problem = front_and_problem
    fig = front_figure(front, highlight=front.knee())
    titles = [a["text"] for a in fig["layout"]["annotations"]]
    ref = make_subplots(rows=2, cols=2, specs=[[{"type": "scene"}, {"type": "xy"}],
                                               [{"type": "xy"}, {"type": "xy"}]],
                        horizontal_spacing=0.12, vertical_spacing=0.12, subplot_titles=titles)
    built = go.Figure(fig).to_dict()["layout"]
    expected = ref.to_dict()["layout"]
    for key in ("xaxis", "yaxis", "xaxis2", "yaxis2", "xaxis3", "yaxis3"):
        assert {k: built[key][k] for k in ("anchor", "domain")} == expected[key], key
    assert built["scene"]["domain"] == expected["scene"]["domain"]
    assert built["annotations"] == expected["annotations"]
    import plotly.io as pio

    assert built["template"] == pio.templates["plotly_white"].to_plotly_json()
    assert [(t.get("xaxis"), t.get("yaxis")) for t in fig["data"] if t["type"] == "scatter"] \
        == [("x", "y")] * 3 + [("x2", "y2")] * 3 + [("x3", "y3")] * 3
    # the grids of more objectives: 2 x 3 cells (4 objectives), the default vertical spacing
    layout, _ = _grid(2, 3, 0.12, 0.3 / 2, scene=False)
    ref = make_subplots(rows=2, cols=3, horizontal_spacing=0.12).to_dict()["layout"]
    assert layout == {k: v for k, v in ref.items() if k != "template"}


@needs_plotly
def test_front_html_without_plotly_graph_objects(front_and_problem, tmp_path):
    """front.html is written by plotly.io from the dict: the graph-object classes (about
    0.1 s to load) are never imported (a fresh interpreter, the front pickled into it)."""
    import pickle

    front, problem = front_and_problem
    (tmp_path / "front.pkl").write_bytes(pickle.dumps(front))
    code = (f"import pickle, sys; from regenopt.optimize.interactive import save_front_html; "
            f"front = pickle.load(open({str(tmp_path / 'front.pkl')!r}, 'rb')); "
            f"save_front_html(front, {str(tmp_path / 'front.html')!r}); "
            f"print(sorted(m for m in sys.modules if m.startswith('plotly.graph_objs.')))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "[]"
    text = (tmp_path / "front.html").read_text(encoding="utf-8")
    assert 'id="regenopt-front"' in text and f"front (nbi, {len(front)} points)" in text


def test_missing_plotly_is_a_clear_import_error(monkeypatch, front_and_problem):
    from regenopt.optimize import interactive

    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.io", None)
    monkeypatch.setitem(sys.modules, "plotly.graph_objects", None)
    assert not interactive.plotly_available()
    with pytest.raises(ImportError, match=re.escape('pip install "regenopt[interactive]"')):
        interactive.front_figure(front_and_problem[0])


def test_pareto_without_plotly_writes_the_rest_and_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.io", None)
    monkeypatch.setitem(sys.modules, "plotly.graph_objects", None)
    out = tmp_path / "o"
    assert main(["pareto", "--preset", "zuo2013-regen", "--points", "6", "--out", str(out),
                 "--json", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [f"regenopt pareto: {INSTALL_HINT}"]
    assert "Traceback" not in captured.err
    assert not (out / "front.html").exists()
    assert (out / "front.csv").exists() and (out / "front_3d.png").exists()
    assert str(out / "front.html") not in json.loads(captured.out)["files"]


def _chromium(*args, tmp_path, timeout=90):
    profile = tmp_path / "chromium-profile"
    profile.mkdir(exist_ok=True)
    return subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={profile}", *args],
        capture_output=True, text=True, timeout=timeout)


@needs_plotly
@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian: apt-get install "
                                             "chromium); the browser test needs it")
def test_pareto_front_html_renders_in_headless_chromium(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["pareto", "--preset", "zuo2013-regen", "--points", "8", "--out", str(out),
                 "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    html = out / "front.html"
    assert str(html) in summary["files"]
    text = html.read_text(encoding="utf-8")
    # self-contained: plotly.js inside (MBs), no script, style or frame loaded from elsewhere
    # (and this machine has no network: the plot below renders from the file alone)
    tags = re.findall(r"<(?:script|link|iframe|img)\b[^>]*>", text)
    assert tags and all("src=" not in t and "href=" not in t for t in tags), tags
    assert len(text) > 1_000_000
    result = _chromium("--virtual-time-budget=10000", "--dump-dom", html.as_uri(),
                       tmp_path=tmp_path)
    dom = result.stdout
    assert 'class="plot-container plotly"' in dom, result.stderr[-2000:]
    assert dom.count('class="main-svg"') >= 2
    # every marker of the three 2-D projections drawn as an svg point: front points,
    # 3 anchors, the knee and the passive car in each (the 3-D view is a WebGL canvas)
    n = summary["points"]
    assert dom.count('class="point"') == 3 * (n + 3 + 2)
    assert "<canvas" in dom and 'class="gl-container"' in dom
    assert "nominal passive car (c2 = 1388 N s/m)" in dom   # legend entry
    shot = tmp_path / "front.png"
    result = _chromium("--virtual-time-budget=10000", "--window-size=1300,1000",
                       f"--screenshot={shot}", html.as_uri(), tmp_path=tmp_path)
    assert shot.is_file() and shot.stat().st_size > 20_000, result.stderr[-2000:]
