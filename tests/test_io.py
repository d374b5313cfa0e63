"""Result writers: atomic, complete, ordinary file modes."""

from __future__ import annotations

import io
import json
import os
import signal
import stat

import pytest

from regenopt.io import write_csv, write_json, write_text


def test_files_get_the_umask_mode_not_0600(tmp_path):
    old = os.umask(0o022)
    try:
        path = write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_unencodable_object_leaves_no_file(tmp_path):
    # an object json cannot encode fails the write before anything reaches the folder (this is
    # not an interrupted write: json.dumps raises before any file is opened; see below)
    with pytest.raises(TypeError):
        write_json(tmp_path / "r.json", {"a": object()})
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- killed writers
#
# A forked child writes over an existing file and is killed (SIGKILL: no cleanup, no finally)
# at a chosen moment; the parent then reads the file. The hooks act on behaviour only: every
# file opened for writing while the writer runs (builtins.open, io.open, os.fdopen) gets a
# write() that writes half of its first chunk, flushes and kills the process; os.replace and
# os.rename kill it before they rename. Whatever the writer's internals, a whole-or-nothing
# writer leaves the old content under the final name. A deliberately naive writer (truncate
# the final file, then write) is run through the same test and must fail it.

_ROWS = [[0.125, 2.5]] * 5000            # ~50 kB: several buffer fills (8 kB)


def _naive_write_text(path, text):
    """Deliberately broken: truncates the final file first, then writes into it."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def _writer_call(writer, target):
    text = "x_m,y_W\n" + "0.125,2.5\n" * len(_ROWS)
    if writer == "naive":
        return lambda: _naive_write_text(target, text)
    if writer == "write_text":
        return lambda: write_text(target, text)
    if writer == "write_json":
        return lambda: write_json(target, {"rows": _ROWS})
    if writer == "write_csv":
        return lambda: write_csv(target, ["x_m", "y_W"], _ROWS)
    from matplotlib.figure import Figure

    from regenopt.io import save_figure

    fig = Figure()
    fig.add_subplot().plot(range(1000))
    fig.savefig(io.BytesIO(), format="png")     # warm up caches before the hooks go in
    return lambda: save_figure(fig, target)


class _Dying:
    """A file object whose first write() writes half its data, flushes and kills the process."""

    def __init__(self, fh):
        self._fh = fh

    def write(self, data):
        self._fh.write(data[: max(1, len(data) // 2)])
        self._fh.flush()
        os.kill(os.getpid(), signal.SIGKILL)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return self._fh.__exit__(*exc)

    def __getattr__(self, name):
        return getattr(self._fh, name)


def _install_hooks(how):
    import builtins

    def die(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGKILL)

    if how == "before-rename":
        os.replace = os.rename = die
        return
    real_open, real_fdopen = builtins.open, os.fdopen

    def writing(mode):
        return any(c in mode for c in "wax+")

    def hooked_open(file, mode="r", *args, **kwargs):
        fh = real_open(file, mode, *args, **kwargs)
        return _Dying(fh) if writing(mode) else fh

    def hooked_fdopen(fd, mode="r", *args, **kwargs):
        fh = real_fdopen(fd, mode, *args, **kwargs)
        return _Dying(fh) if writing(mode) else fh

    builtins.open = io.open = hooked_open
    os.fdopen = hooked_fdopen


def _kill_writer(tmp_path, writer, how, name):
    """Run ``writer`` over an old file in a forked child killed at ``how``: (signal, content, old)."""
    target = tmp_path / name
    old = b"OLD CONTENT\n"
    target.write_bytes(old)
    run = _writer_call(writer, target)
    pid = os.fork()
    if pid == 0:                                   # the child: never returns into pytest
        try:
            _install_hooks(how)
            run()
        finally:
            os._exit(3)                            # reached only if nothing killed the child
    import time

    deadline = time.monotonic() + 60.0             # a hung child fails the test, never hangs it
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            pytest.fail(f"the writer child ({writer}, {how}) did not finish in 60 s")
        time.sleep(0.01)
    killed = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
    return killed, target.read_bytes(), old


_NAIVE = pytest.mark.xfail(strict=True, reason="the deliberately non-atomic writer: shows the "
                                                "test can fail")
_WRITERS = [("write_text", "r.txt"), ("write_json", "r.json"), ("write_csv", "r.csv"),
            ("save_figure", "f.png")]


@pytest.mark.parametrize("writer, name", [*_WRITERS, pytest.param("naive", "r.txt",
                                                                  marks=_NAIVE)])
def test_writer_killed_during_the_write_leaves_the_old_file(tmp_path, writer, name):
    killed, content, old = _kill_writer(tmp_path, writer, "during-write", name)
    assert killed == signal.SIGKILL                # the hook fired: the writer opened a file
    assert content == old


@pytest.mark.parametrize("writer, name", _WRITERS)
def test_writer_killed_before_the_rename_leaves_the_old_file(tmp_path, writer, name):
    killed, content, old = _kill_writer(tmp_path, writer, "before-rename", name)
    assert killed == signal.SIGKILL                # the hook fired: the writer renames
    assert content == old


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
