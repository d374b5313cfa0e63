"""Result files written completely or not at all, with their provenance.

Every writer here writes to a temporary file in the target folder and renames it into place
(:func:`os.replace` is atomic on one file system), so an interrupted run never leaves a
half-written file under the final name.

CSV files are plain (one header row naming each column with its unit, then the data:
``pandas.read_csv(path)`` reads them as is). What describes a table — its notes and its
provenance — goes into the sidecar ``NAME.json`` beside ``NAME.csv`` (:func:`write_csv`,
:func:`write_sidecar`); docs/formats.md lists the files and the sidecar's keys.

Examples
--------
>>> import tempfile, pathlib, json
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = write_json(d / "r.json", {"a": 1.0})
>>> json.loads((d / "r.json").read_text())["a"]
1.0
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

__all__ = ["write_text", "write_json", "write_csv", "csv_text", "write_sidecar", "sidecar_path",
           "save_figure", "json_ready", "provenance", "replace_markdown_section"]


def _umask_mode() -> int:
    """0o666 less the process umask: the mode a plain ``open()`` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (parents created); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; results are ordinary files
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def json_ready(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays as Python types and non-finite floats as strings."""
    try:
        import numpy as np
    except ImportError:  # pragma: no cover
        np = None
    if np is not None and isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if np is not None and isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return "inf" if obj > 0 else ("-inf" if obj < 0 else "nan")
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    return obj


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON, atomically."""
    return write_text(path, json.dumps(json_ready(obj), indent=2) + "\n")


def sidecar_path(path: str | Path) -> Path:
    """The provenance sidecar of a CSV file: ``NAME.json`` beside ``NAME.csv``.

    Raises
    ------
    ValueError
        If ``path`` itself ends in ``.json`` (the sidecar would overwrite it).
    """
    path = Path(path)
    if path.suffix.lower() == ".json":
        raise ValueError(f"a CSV file name must not end in .json (its provenance sidecar is "
                         f"NAME.json); got {str(path)!r}")
    return path.with_suffix(".json")


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> tuple[str, int]:
    """Plain CSV text (one header row, then one row per record) and its number of data rows.

    Floats are written with :func:`repr` (round-trip exact); ``None`` as an empty cell (read
    as NaN by ``pandas.read_csv``); text cells with commas or quotes are quoted.
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    n = 0
    for row in rows:
        writer.writerow([repr(float(v)) if isinstance(v, float) else v for v in row])
        n += 1
    return buf.getvalue(), n


def write_sidecar(path: str | Path, header: Sequence[str], n_rows: int,
                  comments: Sequence[str] = (),
                  provenance: Mapping[str, Any] | None = None) -> Path:
    """Write the sidecar ``NAME.json`` of the CSV file ``path`` atomically; return its path.

    The sidecar holds what a plain CSV cannot: ``file`` (the CSV's name), ``columns`` and
    ``rows`` (to check the CSV against), ``notes`` (``comments``: conventions, conditions,
    units) and ``provenance`` (regenopt version, command, road, seeds ...).
    """
    path = Path(path)
    record: dict[str, Any] = {"file": path.name, "columns": list(header), "rows": int(n_rows)}
    if comments:
        record["notes"] = list(comments)
    if provenance is not None:
        record["provenance"] = dict(provenance)
    return write_json(sidecar_path(path), record)


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]],
              comments: Sequence[str] = (), *,
              provenance: Mapping[str, Any] | None = None) -> Path:
    """Write a plain CSV file atomically (one header row, then data); return its path.

    ``pandas.read_csv(path)`` reads it as is. ``comments`` (lines describing the file) and
    ``provenance`` never go into the CSV: when either is given they are written to the
    sidecar ``NAME.json`` beside it (:func:`write_sidecar`), after the CSV.

    Examples
    --------
    >>> import tempfile, pathlib, json
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = write_csv(d / "t.csv", ["x_m", "y_W"], [[0.1, 2.0]], ["per corner"])
    >>> p.read_text()
    'x_m,y_W\\n0.1,2.0\\n'
    >>> json.loads((d / "t.json").read_text())["notes"]
    ['per corner']
    """
    path = Path(path)
    side = sidecar_path(path) if (comments or provenance is not None) else None
    text, n = csv_text(header, rows)
    write_text(path, text)
    if side is not None:
        write_sidecar(path, header, n, comments, provenance)
    return path


def save_figure(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """Save a matplotlib figure atomically (format from the suffix).

    regenopt's figures are :class:`matplotlib.figure.Figure` objects outside pyplot (nothing to
    close); a pyplot figure passed in is closed, and pyplot is never imported here.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    os.chmod(tmp, _umask_mode())
    try:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", **kwargs)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt = sys.modules.get("matplotlib.pyplot")
        if plt is not None and getattr(fig.canvas, "manager", None) is not None:
            plt.close(fig)
    return path


def provenance(**items: Any) -> dict[str, Any]:
    """A provenance record for result files: regenopt version plus ``items``.

    Put the road convention, q, parameters and seeds in ``items``.
    """
    from . import __version__

    return {"regenopt_version": __version__, **items}


def replace_markdown_section(path: str | Path, text: str) -> Path:
    """Replace one ``## `` section of a Markdown file by ``text``, or append it.

    ``text`` starts with its own ``## heading`` line; the section replaced runs from that
    heading to the next ``## `` heading (or the end). The other sections stay as they are, so
    several scripts can each keep their section of one document up to date.
    """
    path = Path(path)
    heading = text.splitlines()[0] if text.strip() else ""
    if not heading.startswith("## "):
        raise ValueError(f"text must start with a '## ' heading; got {heading[:40]!r}")
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    pattern = re.compile(rf"^{re.escape(heading)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(old):
        new = pattern.sub(lambda _: text.rstrip("\n") + "\n\n", old, count=1)
    else:
        new = (old.rstrip("\n") + "\n\n" if old.strip() else "") + text
    return write_text(path, new.rstrip("\n") + "\n")
