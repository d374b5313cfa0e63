"""Result files written completely or not at all, with their provenance.

Every writer here writes to a temporary file in the target folder and renames it into place
(:func:`os.replace` is atomic on one file system), so an interrupted run never leaves a
half-written file under the final name.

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

__all__ = ["write_text", "write_json", "write_csv", "save_figure", "json_ready", "provenance",
           "replace_markdown_section"]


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


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]],
              comments: Sequence[str] = ()) -> Path:
    """Write a CSV file atomically; ``comments`` become leading ``# `` lines."""
    buf = io.StringIO()
    for line in comments:
        buf.write(f"# {line}\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(float(v)) if isinstance(v, float) else v for v in row])
    return write_text(path, buf.getvalue())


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
