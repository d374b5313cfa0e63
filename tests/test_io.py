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


def test_csv_with_comments(tmp_path):
    path = write_csv(tmp_path / "t.csv", ["x_m", "y_W"], [[0.1, 2.0]], comments=["convention iso8608"])
    assert path.read_text().splitlines() == ["# convention iso8608", "x_m,y_W", "0.1,2.0"]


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
