"""Result writers: atomic, complete, ordinary file modes."""

from __future__ import annotations

import json
import os
import stat

import pytest

from regenopt.io import json_ready, write_csv, write_json, write_text


def test_files_get_the_umask_mode_not_0600(tmp_path):
    old = os.umask(0o022)
    try:
        path = write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_interrupted_write_leaves_no_file(tmp_path):
    # an object json cannot encode fails the write before anything reaches the folder
    with pytest.raises(TypeError):
        write_json(tmp_path / "r.json", {"a": object()})
    assert list(tmp_path.iterdir()) == []


def test_json_ready_never_writes_nan(tmp_path):
    path = write_json(tmp_path / "r.json", {"a": float("inf"), "b": [float("nan")]})
    data = json.loads(path.read_text())
    assert data == {"a": "inf", "b": ["nan"]}
    assert json_ready((1, 2.0)) == [1, 2.0]


def test_csv_comments_go_to_the_sidecar(tmp_path):
    path = write_csv(tmp_path / "t.csv", ["x_m", "y_W"], [[0.1, 2.0]],
                     comments=["convention iso8608"], provenance={"seed": 3})
    assert path.read_text().splitlines() == ["x_m,y_W", "0.1,2.0"]  # plain: no '#' lines
    side = json.loads((tmp_path / "t.json").read_text())
    assert side == {"file": "t.csv", "columns": ["x_m", "y_W"], "rows": 1,
                    "notes": ["convention iso8608"], "provenance": {"seed": 3}}


def test_csv_without_comments_has_no_sidecar(tmp_path):
    write_csv(tmp_path / "t.csv", ["a"], [[1], [2]])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def test_csv_named_json_is_refused_before_writing(tmp_path):
    with pytest.raises(ValueError, match=r"must not end in \.json"):
        write_csv(tmp_path / "t.json", ["a"], [[1]], comments=["x"])
    assert list(tmp_path.iterdir()) == []


def test_csv_cells_round_trip_through_pandas(tmp_path):
    pd = pytest.importorskip("pandas")
    rows = [[0.1, None, "A, rough (class D)", 1], [1e-300, 2.5, 'say "hi"', 0]]
    write_csv(tmp_path / "t.csv", ["x_m", "y_W", "label", "feasible"], rows, comments=["n"])
    frame = pd.read_csv(tmp_path / "t.csv")
    assert list(frame.columns) == ["x_m", "y_W", "label", "feasible"] and len(frame) == 2
    assert frame["x_m"].tolist() == [0.1, 1e-300]          # repr: exact round trip
    assert pd.isna(frame["y_W"][0]) and frame["y_W"][1] == 2.5  # None -> empty -> NaN
    assert frame["label"].tolist() == ["A, rough (class D)", 'say "hi"']


def test_replace_markdown_section_keeps_the_others(tmp_path):
    from regenopt.io import replace_markdown_section

    doc = tmp_path / "d.md"
    doc.write_text("# Title\n\n## A\nold a\n\n## B\nold b\n")
    replace_markdown_section(doc, "## A\nnew a\n")
    assert doc.read_text() == "# Title\n\n## A\nnew a\n\n## B\nold b\n"
    replace_markdown_section(doc, "## C\nc\n")
    assert doc.read_text().endswith("## B\nold b\n\n## C\nc\n")
    with pytest.raises(ValueError, match="must start with a '## ' heading"):
        replace_markdown_section(doc, "no heading")
