"""Result files written completely or not at all, with their provenance.

Every writer here writes to a temporary file in the target folder and renames it into place
(:func:`os.replace` is atomic on one file system), so an interrupted run never leaves a
half-written file under the final name.

A command's files go into one folder as a unit (:func:`result_set`): written into a fresh
hidden sibling folder, which replaces the old folder by one rename when every file is in it, so
a reader finds the complete old set or the complete new one, never a mix.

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

import contextlib
import csv
import glob
import io
import json
import math
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from .errors import ParameterError

__all__ = ["write_text", "write_json", "write_csv", "csv_text", "write_sidecar", "sidecar_path",
           "save_figure", "json_ready", "provenance", "replace_markdown_section", "result_set",
           "MANIFEST", "not_utf8"]


def _umask() -> int:
    """The process umask (read by setting it and setting it back)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _umask_mode() -> int:
    """0o666 less the process umask: the mode a plain ``open()`` would give a new file."""
    return 0o666 & ~_umask()


def _user_path(exc: OSError, mapping: Mapping[str, str]) -> OSError:
    """``exc`` with every file name under a key of ``mapping`` (a temporary file or folder)
    replaced by the path the caller asked for, so that no error names a temporary."""
    for attr in ("filename", "filename2"):
        name = getattr(exc, attr, None)
        if not isinstance(name, str):
            continue
        for tmp, user in mapping.items():
            if name == tmp or name.startswith(tmp + os.sep):
                setattr(exc, attr, user + name[len(tmp):])
                break
    return exc


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (parents created); return the path.

    Raises
    ------
    OSError
        Naming ``path`` (never the temporary file), e.g. ``IsADirectoryError`` when ``path``
        is a folder.
    """
    return _atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8", newline=""))


def _atomic(path: str | Path, write: Callable[[Path], Any]) -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills the temporary file ``.NAME.XXXX.tmp``
    beside it, which is then renamed to ``path`` (removed if anything fails); errors name
    ``path``, never the temporary file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; results are ordinary files
        write(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        if isinstance(exc, OSError):
            raise _user_path(exc, {name: str(path)})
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
    fmt = Path(path).suffix.lstrip(".") or "png"
    try:
        return _atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, **kwargs))
    finally:
        plt = sys.modules.get("matplotlib.pyplot")
        if plt is not None and getattr(fig.canvas, "manager", None) is not None:
            plt.close(fig)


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


#: The file that marks a folder as one result set written by :func:`result_set`.
MANIFEST = "regenopt-set.json"


def not_utf8(source: str | Path, exc: UnicodeDecodeError) -> ParameterError:
    """The one-line error for an input ``source`` (a file name, ``<stdin>``) that is not UTF-8.

    Examples
    --------
    >>> try:
    ...     bytes([97, 255]).decode("utf-8")
    ... except UnicodeDecodeError as exc:
    ...     print(not_utf8("log.csv", exc))
    log.csv: not UTF-8 text (invalid start byte at byte 1); save it as UTF-8
    """
    return ParameterError(f"{source}: not UTF-8 text ({exc.reason} at byte {exc.start}); "
                          "save it as UTF-8")


class _Lock:
    """An exclusive lock on writing ``target``: the file ``.NAME.lock`` beside it.

    With :mod:`fcntl` (POSIX) the lock is an ``flock`` the system drops when the process ends
    (also by SIGKILL), so a killed writer never blocks the next one; elsewhere the lock file is
    created with ``O_EXCL`` and a stale one must be removed by hand (the message names it).
    The lock file is removed when the lock is released.
    """

    def __init__(self, target: Path, label: str, shown: str) -> None:
        self.path = target.parent / f".{target.name}.lock"
        self.shown, self.label = shown, label
        self.fd: int | None = None

    def _busy(self, pid: str, stale_hint: bool) -> ParameterError:
        who = f" (pid {pid})" if pid else ""
        hint = (f"; if no regenopt process is running, remove {str(self.path)!r}"
                if stale_hint else "")
        return ParameterError(f"{self.label} {self.shown!r} is being written by another "
                              f"regenopt process{who}: wait for it to finish or choose another "
                              f"path{hint}")

    def __enter__(self) -> "_Lock":
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            try:
                self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                raise self._busy(_read_pid(self.path), True) from None
        else:
            while True:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    raise self._busy(_read_pid(self.path), False) from None
                # the previous holder may have removed the file between our open and flock:
                # then this lock is on a file nobody else sees; take the lock again
                try:
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if same:
                    self.fd = fd
                    break
                os.close(fd)
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"{os.getpid()}\n".encode())
        return self

    def __exit__(self, *exc: Any) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)  # before closing: nobody can lock this file after us
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def _read_pid(path: Path) -> str:
    with contextlib.suppress(OSError, UnicodeDecodeError):
        return path.read_text(encoding="utf-8").strip()
    return ""


def _exchange(a: Path, b: Path) -> bool:
    """Swap the paths ``a`` and ``b`` in one step (Linux ``renameat2(RENAME_EXCHANGE)``).

    False where the system or the file system cannot (the caller then renames twice).
    """
    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    import errno

    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _stale(target: Path, file_mode: bool) -> list[Path]:
    """What earlier writers of ``target`` left when they were killed: staging folders,
    old sets moved aside, and (file mode) temporary files of the file and its sidecar."""
    parent, name = target.parent, glob.escape(target.name)
    found = [*parent.glob(f".{name}.*.partial"), *parent.glob(f".{name}.*.old")]
    if file_mode:
        for n in {target.name, target.with_suffix(".json").name}:
            found += parent.glob(f".{glob.escape(n)}.*.tmp")
    return found


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def _is_result_set(folder: Path) -> bool:
    """Whether ``folder`` is empty or holds a :data:`MANIFEST` written by :func:`result_set`."""
    if not any(folder.iterdir()):
        return True
    try:
        record = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(record, dict) and record.get("regenopt_result_set") == 1


def _manifest(folder: Path, command: str) -> dict[str, Any]:
    from . import __version__

    files = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
    return {"regenopt_result_set": 1, "command": command, "regenopt_version": __version__,
            "files": [{"name": f, "bytes": (folder / f).stat().st_size} for f in files]}


@contextlib.contextmanager
def result_set(path: str | Path, *, command: str, single_file: bool = False,
               label: str = "path") -> Iterator[Path]:
    """Write a set of result files as a unit: the complete old set or the complete new one.

    A context manager. Inside it the caller writes every file into the path it yields: a fresh
    hidden folder ``.NAME.XXXX.partial`` beside ``path``. When the block ends normally a
    manifest :data:`MANIFEST` (``regenopt_result_set``, ``command``, ``regenopt_version``,
    ``files`` with their sizes [bytes]) is written into it last, and the folder takes the
    place of ``path`` in one step: on Linux ``renameat2(RENAME_EXCHANGE)`` swaps the two
    folders; elsewhere the old folder is renamed aside, the new one renamed into place and the
    old one removed after (a writer killed between the two renames leaves no ``path``; the next
    run puts the old set back). When the block raises (an error, KeyboardInterrupt) the new
    files are removed and ``path`` is left as it was.

    While the block runs, the lock file ``.NAME.lock`` beside ``path`` keeps a second writer
    out (it is refused at once, naming the first writer's pid). Under the lock, what killed
    writers of the same ``path`` left (``.NAME.*.partial``, ``.NAME.*.old``) is removed first.

    Parameters
    ----------
    path : str or Path
        The folder of the set. It may exist only as a folder that is empty or was written by
        this function (it holds :data:`MANIFEST`): a folder of other files is refused, because
        it would be replaced as a whole.
    command : str
        What writes the set (recorded in the manifest).
    single_file : bool
        The set is the file ``path`` and its sidecar (:func:`sidecar_path`) instead of a
        folder: the block gets ``.NAME.XXXX.partial/NAME`` and writes the file (and sidecar)
        there; they are then renamed beside ``path``, the file first (no manifest; an
        existing file of that name is replaced). Stale temporaries ``.NAME.*.tmp`` of the
        file and its sidecar are removed too.
    label : str
        The parameter's name in error messages (``"--out"`` on the command line).

    Yields
    ------
    Path
        Where to write: the staging folder, or (``single_file``) the file in it.

    Raises
    ------
    ParameterError
        For an empty path, a file where a folder is wanted (or a folder where a file is), a
        folder of other files, or another writer holding the lock.
    OSError
        From the block or the renames, naming ``path`` and the files under it, never the
        staging folder.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with result_set(d, command="demo") as tmp:
    ...     _ = write_text(tmp / "a.txt", "new")
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'regenopt-set.json']
    """
    text = str(path)
    if not text.strip():
        raise ParameterError(f"{label} must not be empty; got {text!r}")
    target = Path(os.path.realpath(path) if os.path.islink(path) else os.path.abspath(path))
    if single_file:
        if target.is_dir():
            raise ParameterError(f"{label} {text!r} is a folder; give a file name")
        try:
            side = sidecar_path(target)
        except ValueError as exc:
            raise ParameterError(f"{label}: {exc}") from None
    elif target.exists() and not target.is_dir():
        raise ParameterError(f"{label} must be a folder; {text!r} is a file")
    else:
        here = Path.cwd()
        if here == target or target in here.parents:
            raise ParameterError(f"{label} {text!r} is the current folder or holds it; "
                                 "regenopt replaces its result folder as a whole: give a "
                                 "folder inside it")
    parent = target.parent
    parent.mkdir(parents=True, exist_ok=True)
    with _Lock(target, label, text):
        stale = _stale(target, single_file)
        old = [p for p in stale if p.name.endswith(".old") and p.is_dir()]
        if not single_file and not target.exists() and old:  # killed between two renames
            newest = max(old, key=lambda p: p.stat().st_mtime)
            try:
                os.rename(newest, target)
            except OSError as exc:
                raise _user_path(exc, {str(newest): text, str(target): text})
        for p in stale:
            _remove(p)
        if not single_file and target.is_dir() and not _is_result_set(target):
            raise ParameterError(
                f"{label} {text!r} holds files that are not a regenopt result set (no "
                f"{MANIFEST}); regenopt replaces its result folder as a whole: give a new or "
                "empty folder")
        staging = Path(tempfile.mkdtemp(dir=parent, prefix=f".{target.name}.",
                                        suffix=".partial"))
        if single_file:  # the error names the user's file (and its sidecar) beside it
            folder = os.path.dirname(text)
            shown = {str(staging / n): os.path.join(folder, n)
                     for n in (target.name, side.name)}
            shown[str(staging)] = folder or "."
        else:
            shown = {str(staging): text, str(target): text}
        try:
            os.chmod(staging, 0o777 & ~_umask())
            yield staging / target.name if single_file else staging
            if single_file:
                names = sorted(p.name for p in staging.iterdir())
                for name in sorted(names, key=lambda n: n != target.name):
                    os.replace(staging / name, parent / name)
            else:
                write_json(staging / MANIFEST, _manifest(staging, command))
                _commit(staging, target)
        except OSError as exc:
            raise _user_path(exc, shown)
        finally:
            _remove(staging)


def _commit(staging: Path, target: Path) -> None:
    """Put the complete folder ``staging`` in the place of ``target`` (see :func:`result_set`);
    afterwards ``staging`` holds the old set or nothing, for the caller to remove."""
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        return
    aside = target.parent / f".{target.name}.{os.getpid()}.{os.urandom(4).hex()}.old"
    try:
        os.rename(target, aside)
    except OSError as exc:
        raise _user_path(exc, {str(aside): str(target)})
    try:
        os.rename(staging, target)
    except BaseException as exc:
        os.rename(aside, target)
        if isinstance(exc, OSError):
            raise _user_path(exc, {str(aside): str(target)})
        raise
    _remove(aside)
