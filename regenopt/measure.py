"""Processing of measured suspension (or shock-absorber) displacement logs, as in the seed's §4.

Pipeline (Zuo & Zhang 2013, §4.2):

1. displacement d[k] sampled at fs [Hz], along the shock absorber or vertical;
2. velocity by spectral differentiation (:func:`spectral_derivative`): the Fourier transform
   of the record's even extension times jω, so the gain is exactly ω at every frequency up to
   fs/2 (a central difference, :func:`numpy.gradient`, has gain sin(ωΔt)/(ωΔt): 0.92 for an
   11 Hz wheel hop at 100 Hz, −15 % in its power). A smooth correction matches the end slopes
   first, so the extension has almost no kink for the transform to ring on;
3. a Butterworth band-pass 0.1-100 Hz of order 4 (:func:`scipy.signal.butter` with ``N=4``,
   i.e. MATLAB's ``butter(4, [0.1 100]/(fs/2))``, a band-pass of 8 poles) applied forwards and
   backwards (as :func:`scipy.signal.sosfiltfilt`): no phase distortion; the magnitude response is
   squared. The record is extended at both ends by its mirror image (even extension) over three
   periods of the low band edge (30 s), so most of the slow start-up transient of the 0.1 Hz
   edge stays in the padding; what remains (of the order of 1 % of the velocity, within about
   10 s of either end of the log) is negligible in the statistics of a long log. When
   fs/2 <= 100 Hz the upper band edge lies at or beyond Nyquist and only the 0.1 Hz high-pass
   is applied (recorded in the result's ``filter`` field). Below :data:`LOW_FS_WARNING_HZ`
   the result carries a warning (``warnings``): see there;
4. the mounting-angle correction: a shock absorber at angle θ to the vertical moves cos θ times
   the vertical suspension stroke, so vertical displacement and velocity are the measured ones
   times 1/cos θ;
5. RMS displacement (about its mean), RMS velocity, the instantaneous dissipated power
   P(t) = c v(t)² and its mean (seed Eq. 16) with a batch-means confidence interval.

``damping`` is the damping coefficient c [N s/m] on the vertical axis (as in the quarter-car
model) by default; with ``damping_axis="shock"`` it is the damper's own coefficient along its
axis, c_shock = c_vertical / cos²θ (the seed's 1995 N s/m shock ↔ 1500 N s/m vertical at 30°).
The power is the same either way: c_shock v_shock² = c_vertical v_vertical².

Log files (CSV)
---------------
A plain CSV file: the first line is the header; then one row per sample, comma-separated,
``.`` as decimal point. Lines starting with ``#`` are comments (older ``regenopt simulate``
logs carry their provenance there as one JSON line). A sidecar ``NAME.json`` beside
``NAME.csv`` (as ``regenopt simulate --out NAME.csv`` writes it) is read as the log's
provenance (:attr:`MeasuredLog.provenance`). Column names carry their unit after the last
underscore:

=====================  ==========================================================
``time_s``             sample time [s] (optional; checked for uniform sampling)
``stroke_m``           vertical suspension stroke x2 - x1 [m] (``stroke_mm`` in mm)
``shock_m``            displacement along the shock absorber [m] (``shock_mm`` in mm)
=====================  ==========================================================

Other columns are ignored. ``regenopt simulate --out LOG.csv`` writes this format.

A log of a vehicle with several corners (``regenopt simulate --vehicle zuo2013-half-car``)
has one displacement column per corner, prefixed with the corner's name as the model's
outputs and indices are: ``front.stroke_m``, ``rear.stroke_m`` (:func:`corner_columns`;
:func:`parse_corner_logs` reads them all in one pass, each corner then processed with its own
damping).

Examples
--------
>>> import numpy as np
>>> fs = 1000.0
>>> t = np.arange(int(60 * fs)) / fs
>>> d = 0.005 * np.sin(2 * np.pi * 1.5 * t)            # 5 mm at 1.5 Hz
>>> m = process(d, fs, damping=1500.0)
>>> round(m.displacement_rms_m, 5), round(m.velocity_rms_m_s, 4)   # 5e-3/sqrt2, 2 pi 1.5 x
(0.00354, 0.0333)
>>> round(m.power_mean_W, 3)                         # c v_rms^2
1.665
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NoReturn, Sequence

import numpy as np
import scipy.fft
import scipy.signal
import scipy.stats

from .errors import ParameterError
from .io import not_utf8
from .params import check_number

__all__ = [
    "MeasuredLog",
    "Measurement",
    "read_log",
    "parse_log",
    "parse_corner_logs",
    "read_corner_logs",
    "corner_columns",
    "combined_power",
    "process",
    "spectral_derivative",
    "plot_displacement",
    "plot_velocity",
    "plot_psd",
    "displacement_velocity_psd",
    "plot_power",
    "DISPLACEMENT_COLUMNS",
    "DEFAULT_BAND",
    "LOW_FS_WARNING_HZ",
]

#: Recognised displacement columns and their factor to metres.
DISPLACEMENT_COLUMNS: dict[str, tuple[str, float]] = {
    "stroke_m": ("vertical", 1.0),
    "stroke_mm": ("vertical", 1e-3),
    "shock_m": ("shock", 1.0),
    "shock_mm": ("shock", 1e-3),
}

#: The seed's band [Hz].
DEFAULT_BAND = (0.1, 100.0)

#: Sampling frequency below which :func:`process` warns [Hz]: 10 times a 15 Hz wheel hop (the
#: upper end of passenger cars' 10-15 Hz). The derivative is exact up to fs/2; what a log
#: cannot hold is the velocity above fs/2, the tail of the wheel-hop band (its PSD falls
#: steeply above the hop). On the zuo2013-midsize quarter car (wheel hop 11.3 Hz, 60 mph) the
#: velocity variance above fs/2 is 0.1 % at fs = 100 Hz and 1.1 % at 50 Hz, and the mean power
#: of the same log thinned from 1000 Hz reads -0.05 % and -0.5 %; fs >= 10 f_hop (fs/2 >= 5
#: f_hop) keeps that share near 0.1 % for any hop up to 15 Hz.
LOW_FS_WARNING_HZ = 150.0

#: Relative tolerance of the time step in a log's ``time_s`` column.
_TIME_STEP_RTOL = 1e-3


@dataclass(frozen=True)
class MeasuredLog:
    """A displacement log read from a CSV file.

    Attributes
    ----------
    source : str
        File name (or ``"<stdin>"``) for messages.
    column : str
        The displacement column used.
    axis : {"vertical", "shock"}
        Whether the column is the vertical stroke or the displacement along the shock.
    displacement : numpy.ndarray
        Displacement [m].
    fs : float
        Sampling frequency [Hz] (from ``time_s`` or given).
    time : numpy.ndarray or None
        The ``time_s`` column [s], if any.
    comments : tuple of str
        The file's ``#`` lines (provenance of an older simulated log).
    provenance : dict or None
        The provenance of a simulated log: the ``provenance`` of its sidecar ``NAME.json``
        (:func:`read_log`), or the JSON object of a ``#`` line of an older log; None if
        neither.
    """

    source: str
    column: str
    axis: str
    displacement: np.ndarray
    fs: float
    time: np.ndarray | None = None
    comments: tuple[str, ...] = ()
    provenance: dict[str, Any] | None = None


def read_log(path: str | Path, *, fs: float | None = None, column: str | None = None
             ) -> MeasuredLog:
    """Read a displacement log (see the module notes for the format).

    Parameters
    ----------
    path : str or Path
        CSV file.
    fs : float, optional
        Sampling frequency [Hz]; required when the log has no ``time_s`` column, checked
        against it otherwise.
    column : str, optional
        Displacement column; default the only one of :data:`DISPLACEMENT_COLUMNS` present.

    Raises
    ------
    ParameterError
        One line naming the problem and the line of the file: missing column, non-numeric
        cell, missing cell, non-uniform sampling, fs inconsistent with ``time_s``.
    """
    p = Path(path)
    text = _read_text(p)
    log = parse_log(text, fs=fs, column=column, source=str(p))
    record = _sidecar_provenance(p)
    return log if record is None else dataclasses.replace(log, provenance=record)


def _read_text(path: Path) -> str:
    """The text of the log ``path`` (UTF-8, a byte-order mark dropped); errors name the file."""
    try:
        return path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise ParameterError(f"cannot read log {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise not_utf8(f"log {str(path)!r}", exc) from None


def _sidecar_provenance(path: Path) -> dict[str, Any] | None:
    """The ``provenance`` of the sidecar ``NAME.json`` of ``path``, or None.

    Only a sidecar that names this file (``"file": "NAME.csv"``, as
    :func:`regenopt.io.write_sidecar` writes it) counts; any other ``NAME.json`` beside a
    measured log (unreadable, another file's, not regenopt's) is left alone.
    """
    side = path.with_suffix(".json")
    if path.suffix.lower() == ".json" or not side.is_file():
        return None
    try:
        record = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("file") != path.name:
        return None
    prov = record.get("provenance")
    return dict(prov) if isinstance(prov, dict) else None


def _comment_provenance(comments: Sequence[str]) -> dict[str, Any] | None:
    """The first ``#`` line that is a JSON object (older simulated logs), or None."""
    for line in comments:
        if line.startswith("{"):
            try:
                record = json.loads(line)
            except ValueError:
                continue
            if isinstance(record, dict):
                return record
    return None


def _fail(source: str, message: str) -> NoReturn:
    raise ParameterError(f"{source}: {message}")


def _fast_columns(text: str, header_at: int, names: list[str], idx: dict[str, int]
                  ) -> dict[str, np.ndarray] | None:
    """The columns by :func:`numpy.loadtxt` (C speed), or None if anything is irregular.

    None sends the caller to :func:`_checked_columns`, which finds and names the bad line.
    """
    rest = text.split("\n", header_at + 1)[-1]
    if any(ch in rest for ch in "# \r\t") or "\n\n" in rest.rstrip("\n"):
        return None
    n_rows = len(rest.split())                      # non-empty lines (no blanks inside)
    if n_rows < 1 or rest.count(",") != (len(names) - 1) * n_rows:
        return None
    try:
        data = np.loadtxt(io.StringIO(rest), delimiter=",", usecols=list(idx.values()),
                          ndmin=2, dtype=float)
    except ValueError:
        return None
    if data.shape[0] != n_rows or not np.all(np.isfinite(data)):
        return None
    return {c: data[:, k].copy() for k, c in enumerate(idx)}


def _checked_columns(lines: list[str], header_at: int, names: list[str], idx: dict[str, int],
                     source: str) -> tuple[dict[str, np.ndarray], list[int]]:
    """The columns and the line of each row, cell by cell; raises naming the first bad line."""
    width = len(names)
    body = []
    rows_line = []
    for i in range(header_at + 1, len(lines)):
        line = lines[i]
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = line.split(",")
        if len(cells) != width:
            _fail(source, f"line {i + 1}: {len(cells)} cells, the header has {width}")
        body.append(cells)
        rows_line.append(i + 1)
    if not body:
        _fail(source, "no data rows after the header")
    columns: dict[str, np.ndarray] = {}
    for c, j in idx.items():
        cells = [row[j] for row in body]
        for r, cell in enumerate(cells):
            try:
                ok = math.isfinite(float(cell))
            except ValueError:
                ok = False
            if not ok:
                _fail(source, f"line {rows_line[r]}, column {c!r}: {cell.strip()!r} is not a "
                              "finite number")
        columns[c] = np.array(cells, dtype=float)
    return columns, rows_line


def _header(text: str, source: str) -> tuple[list[str], list[str], int, list[str]]:
    """(lines, comments before the header, header line index, column names).

    A UTF-8 byte-order mark at the start of ``text`` is dropped; a column name that appears
    twice in the header is refused (which of the two would be the data is not known).
    """
    lines = text.removeprefix("\ufeff").splitlines()
    comments = []
    header_at = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("#"):
            comments.append(stripped.lstrip("#").strip())
            continue
        if stripped:
            header_at = i
            break
    if header_at is None:
        _fail(source, "no header line (expected e.g. 'time_s,stroke_m')")
    names = [c.strip() for c in lines[header_at].split(",")]
    seen: dict[str, int] = {}
    for k, name in enumerate(names, start=1):
        if name in seen:
            _fail(source, f"column {name!r} appears twice in the header (line {header_at + 1}, "
                          f"columns {seen[name]} and {k}): keep one")
        seen[name] = k
    return lines, comments, header_at, names


def _column_unit(column: str, source: str) -> tuple[str, float]:
    """(axis, factor to metres) of a displacement column (``front.stroke_m`` as ``stroke_m``)."""
    local = column.rsplit(".", 1)[-1]
    if local in DISPLACEMENT_COLUMNS:
        return DISPLACEMENT_COLUMNS[local]
    suffix = column.rsplit("_", 1)[-1] if "_" in column else ""
    if suffix in ("m", "mm"):
        return "vertical", 1.0 if suffix == "m" else 1e-3
    _fail(source, f"column {column!r} has no length unit suffix (_m or _mm)")


def corner_columns(names: Sequence[str]) -> dict[str, str]:
    """Per-corner displacement columns of a header: corner -> column, in header order.

    A column ``<corner>.<name>`` with ``<name>`` one of :data:`DISPLACEMENT_COLUMNS` is the
    displacement of that corner (``front.stroke_m``, ``rear.stroke_m`` as written by
    ``regenopt simulate`` on a half car). Unprefixed columns are not included.

    Raises
    ------
    ParameterError
        If a corner has several displacement columns.
    """
    out: dict[str, str] = {}
    for column in names:
        if "." not in column:
            continue
        corner, local = column.rsplit(".", 1)
        if local in DISPLACEMENT_COLUMNS and corner:
            if corner in out:
                raise ParameterError(f"several displacement columns for corner {corner!r} "
                                     f"({out[corner]}, {column}): keep one")
            out[corner] = column
    return out


def _read_columns(text: str, lines: list[str], header_at: int, names: list[str],
                  columns: list[str], fs: float | None, source: str
                  ) -> tuple[dict[str, np.ndarray], np.ndarray | None, float]:
    """The displacement ``columns`` (raw, file units), the time column and fs, checked."""
    line_no = header_at + 1
    for column in columns:
        if column not in names:
            _fail(source, f"no column {column!r} in the header (line {line_no}); columns: "
                          f"{', '.join(names)}")
    want = list(columns) + (["time_s"] if "time_s" in names else [])
    idx = {c: names.index(c) for c in want}
    data = _fast_columns(text, header_at, names, idx)
    if data is None:
        data, rows_line = _checked_columns(lines, header_at, names, idx, source)
    else:  # no comment or blank line among the rows: row r is on line header + 2 + r
        rows_line = list(range(header_at + 2, header_at + 2 + data[columns[0]].size))
    time = data.get("time_s")
    if time is not None:
        dt = np.diff(time)
        if dt.size == 0:
            _fail(source, "only one data row")
        step = float(np.median(dt))
        if not step > 0:
            _fail(source, f"time_s does not increase (median step {step:g} s)")
        bad = np.flatnonzero(np.abs(dt - step) > _TIME_STEP_RTOL * step)
        if bad.size:
            r = int(bad[0]) + 1
            _fail(source, f"non-uniform sampling at line {rows_line[r]}: time step "
                          f"{dt[r - 1]:.6g} s, the log's step is {step:.6g} s")
        fs_time = float(f"{1.0 / step:.10g}")  # the rate, not the rounding of time_s
        if fs is not None:
            fs = check_number("fs", fs, unit="Hz", description="sampling frequency",
                              positive=True)
            if abs(fs - fs_time) > _TIME_STEP_RTOL * fs_time:
                _fail(source, f"--fs {fs:g} Hz disagrees with the time_s column "
                              f"({fs_time:.6g} Hz)")
        fs = fs_time if fs is None else fs
    elif fs is None:
        _fail(source, "no time_s column: give the sampling frequency fs [Hz]")
    else:
        fs = check_number("fs", fs, unit="Hz", description="sampling frequency", positive=True)
    return data, time, float(fs)


def parse_log(text: str, *, fs: float | None = None, column: str | None = None,
              source: str = "<log>") -> MeasuredLog:
    """Parse the text of a displacement log (see :func:`read_log`).

    A log with per-corner columns only (``front.stroke_m``, ``rear.stroke_m``: a half car)
    needs ``column``, or :func:`parse_corner_logs` for every corner at once.
    """
    lines, comments, header_at, names = _header(text, source)
    line_no = header_at + 1
    if column is None:
        present = [c for c in names if c in DISPLACEMENT_COLUMNS]
        if not present:
            per_corner = corner_columns(names)
            if per_corner:
                _fail(source, f"per-corner displacement columns "
                              f"({', '.join(per_corner.values())}) in the header (line "
                              f"{line_no}): choose one, or read every corner "
                              "(parse_corner_logs)")
            _fail(source, f"no displacement column in the header (line {line_no}): expected one "
                          f"of {', '.join(DISPLACEMENT_COLUMNS)}; found {', '.join(names)}")
        if len(present) > 1:
            _fail(source, f"several displacement columns ({', '.join(present)}) in the header "
                          f"(line {line_no}): choose one")
        column = present[0]
    if column not in names:
        _fail(source, f"no column {column!r} in the header (line {line_no}); columns: "
                      f"{', '.join(names)}")
    axis, factor = _column_unit(column, source)
    data, time, fs = _read_columns(text, lines, header_at, names, [column], fs, source)
    return MeasuredLog(source=source, column=column, axis=axis,
                       displacement=data[column] * factor, fs=fs, time=time,
                       comments=tuple(comments), provenance=_comment_provenance(comments))


def parse_corner_logs(text: str, *, fs: float | None = None, source: str = "<log>"
                      ) -> dict[str, MeasuredLog]:
    """Every corner's displacement log from one file: corner -> :class:`MeasuredLog`.

    A log with per-corner columns (:func:`corner_columns`: ``front.stroke_m``,
    ``rear.stroke_m``) gives one entry per corner, read in one pass; a quarter-car log (one
    unprefixed column, e.g. ``stroke_m``) gives the single entry ``""`` (as
    :func:`parse_log`).
    """
    lines, comments, header_at, names = _header(text, source)
    per_corner = corner_columns(names)
    if not per_corner or any(c in DISPLACEMENT_COLUMNS for c in names):
        return {"": parse_log(text, fs=fs, source=source)}
    units = {c: _column_unit(col, source) for c, col in per_corner.items()}
    data, time, fs = _read_columns(text, lines, header_at, names, list(per_corner.values()),
                                   fs, source)
    record = _comment_provenance(comments)
    return {c: MeasuredLog(source=source, column=col, axis=units[c][0],
                           displacement=data[col] * units[c][1], fs=fs, time=time,
                           comments=tuple(comments), provenance=record)
            for c, col in per_corner.items()}


def read_corner_logs(path: str | Path, *, fs: float | None = None) -> dict[str, MeasuredLog]:
    """:func:`parse_corner_logs` of a file (errors as :func:`read_log`)."""
    p = Path(path)
    text = _read_text(p)
    logs = parse_corner_logs(text, fs=fs, source=str(p))
    record = _sidecar_provenance(p)
    if record is None:
        return logs
    return {c: dataclasses.replace(log, provenance=record) for c, log in logs.items()}


@dataclass(frozen=True)
class Measurement:
    """Statistics of a processed displacement log (vertical suspension quantities, SI units).

    Attributes
    ----------
    fs : float
        Sampling frequency [Hz].
    angle_deg : float
        Mounting angle θ of the shock absorber to the vertical [deg].
    damping_vertical : float
        Damping coefficient on the vertical axis used for the power [N s/m].
    displacement, velocity, power : numpy.ndarray
        Vertical displacement about its mean [m], filtered vertical velocity [m/s],
        instantaneous dissipated power c v² [W].
    displacement_rms_m, velocity_rms_m_s : float
        RMS values.
    power_mean_W : float
        Mean dissipated power (seed Eq. 16) [W].
    power_mean_ci_W : float
        Half-width of the 95 % batch-means confidence interval of ``power_mean_W`` [W].
    power_rms_W, power_peak_W, velocity_peak_m_s, displacement_peak_to_peak_m : float
    filter : str
        The filter that was applied.
    batches : int
        Number of batches of the confidence interval.
    warnings : tuple of str
        One line each: conditions under which the statistics may be biased (a sampling
        frequency below :data:`LOW_FS_WARNING_HZ`).
    """

    fs: float
    angle_deg: float
    damping_vertical: float
    displacement: np.ndarray = field(repr=False)
    velocity: np.ndarray = field(repr=False)
    power: np.ndarray = field(repr=False)
    displacement_rms_m: float
    velocity_rms_m_s: float
    power_mean_W: float
    power_mean_ci_W: float
    power_rms_W: float
    power_peak_W: float
    velocity_peak_m_s: float
    displacement_peak_to_peak_m: float
    filter: str
    batches: int
    warnings: tuple[str, ...] = ()

    @property
    def time(self) -> np.ndarray:
        """Sample times from 0 [s]."""
        return np.arange(self.displacement.size) / self.fs

    def as_dict(self) -> dict[str, Any]:
        """The statistics (no traces), JSON-ready."""
        return {
            "displacement_rms_m": self.displacement_rms_m,
            "velocity_rms_m_s": self.velocity_rms_m_s,
            "power_mean_W": self.power_mean_W,
            "power_mean_ci95_W": self.power_mean_ci_W,
            "power_rms_W": self.power_rms_W,
            "power_peak_W": self.power_peak_W,
            "velocity_peak_m_s": self.velocity_peak_m_s,
            "displacement_peak_to_peak_m": self.displacement_peak_to_peak_m,
            "fs_Hz": self.fs,
            "samples": int(self.displacement.size),
            "duration_s": self.displacement.size / self.fs,
            "angle_deg": self.angle_deg,
            "damping_vertical_N_s_per_m": self.damping_vertical,
            "derivative": DERIVATIVE,
            "filter": self.filter,
            "ci_method": f"batch means over {self.batches} consecutive batches, Student t",
        }


def _band_filter(fs: float, band: tuple[float, float], order: int
                 ) -> tuple[np.ndarray, str]:
    lo, hi = band
    nyquist = 0.5 * fs
    if not 0 < lo < nyquist:
        raise ParameterError(
            f"the band's low edge {lo:g} Hz must lie in (0, fs/2 = {nyquist:g} Hz)"
        )
    if hi >= nyquist * (1.0 - 1e-6):  # at Nyquist (to rounding of a logged time column) or above
        sos = scipy.signal.butter(order, lo, btype="highpass", fs=fs, output="sos")
        return sos, (f"Butterworth high-pass {lo:g} Hz, order {order}, zero-phase "
                     "(forward-backward); "
                     f"the {hi:g} Hz upper edge is at or above fs/2 = {nyquist:g} Hz and was "
                     "not applied")
    sos = scipy.signal.butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")
    return sos, (f"Butterworth band-pass {lo:g}-{hi:g} Hz, order {order}, zero-phase "
                 "(forward-backward)")


#: How :func:`process` differentiates (the ``derivative`` entry of :meth:`Measurement.as_dict`).
DERIVATIVE = ("spectral (j omega on the even extension, end slopes matched): gain exact up to "
              "fs/2")

#: One-sided five-point first-derivative stencil (error O(h⁴)), for the end slopes.
_END_STENCIL = np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0


def spectral_derivative(x: Any, fs: float) -> np.ndarray:
    """Time derivative of a uniformly sampled record with gain exactly ω up to fs/2.

    The record is extended by its mirror image about the first and last samples (the
    whole-sample even extension, period 2(n − 1) samples, continuous), transformed, multiplied
    by jω and transformed back; the Nyquist bin, whose derivative a real record cannot carry, is
    dropped. The even extension's derivative changes sign at the mirror points, a jump of twice
    the end slopes on which the transform would ring (a Gibbs error of the order of the slope
    over the first few samples; for the 11 Hz tone of a 100 Hz log −9e-5 of the mean power over
    300 s). So first a smooth function g, g'(t) linear from the slope at the first sample to the
    slope at the last (five-point one-sided differences), is subtracted; the residual's
    derivative is taken spectrally and g' added back exactly. What is left of the jump is the
    end slopes' estimation error, O((ωΔt)⁴): for a tone at 14.5 Hz sampled at 100 Hz 0.3 % of
    its velocity amplitude 10 samples from an end, for one near fs/2 (40 Hz at 100 Hz) 11 %,
    decaying as 1/distance (2 % at 50 samples); the interior is exact. Cost: one real FFT of
    2(n − 1) samples and its inverse (0.04 s for 600 000 samples; up to about 0.5 s when
    2(n − 1) has a large prime factor).

    Parameters
    ----------
    x : array_like
        Samples [any unit], at least 5.
    fs : float
        Sampling frequency [Hz].

    Returns
    -------
    numpy.ndarray
        dx/dt at the samples [unit/s].

    Examples
    --------
    >>> import numpy as np
    >>> fs = 100.0
    >>> t = np.arange(3000) / fs
    >>> w = 2 * np.pi * 11                                  # 11 Hz at 100 Hz: w h = 0.69
    >>> x = np.sin(w * t)
    >>> def gain(v): return float(np.sqrt(np.mean(v * v)) / (w / np.sqrt(2)))
    >>> round(gain(spectral_derivative(x, fs)), 4), round(gain(np.gradient(x, 1 / fs)), 4)
    (1.0, 0.9222)
    """
    f = check_number("fs", fs, unit="Hz", description="sampling frequency", positive=True)
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < _END_STENCIL.size:
        raise ParameterError(f"spectral_derivative needs a 1-D record of at least "
                             f"{_END_STENCIL.size} samples; got shape {x.shape}")
    n = x.size
    h = 1.0 / f
    span = (n - 1) * h
    s0 = float(_END_STENCIL @ x[:5]) / h
    s1 = -float(_END_STENCIL @ x[:-6:-1]) / h
    t = np.arange(n) * h
    slope = s0 + (s1 - s0) * t / span                      # g'(t)
    r = x - (s0 * t + (s1 - s0) * t * t / (2.0 * span))    # x - g: end slopes about 0
    ext = np.concatenate([r, r[-2:0:-1]])                  # period 2(n - 1), mirrored at 0, n-1
    m = ext.size
    gain = 2j * np.pi * scipy.fft.rfftfreq(m, h)
    if m % 2 == 0:
        gain[-1] = 0.0                                     # the Nyquist bin has no derivative
    return scipy.fft.irfft(scipy.fft.rfft(ext) * gain, m)[:n] + slope


def _zero_phase(sos: np.ndarray, x: np.ndarray, padlen: int) -> np.ndarray:
    """Forward-backward filtering of ``x`` with even extension by ``padlen`` samples.

    What :func:`scipy.signal.sosfiltfilt` does, but starting from a zero filter state inside the
    long padding instead of its steady-state initial conditions (:func:`scipy.signal.sosfilt_zi`
    is singular to working precision for a 0.1 Hz high-pass at a few hundred Hz).
    """
    ext = np.concatenate([x[padlen:0:-1], x, x[-2:-padlen - 2:-1]])
    y = scipy.signal.sosfilt(sos, ext)
    y = scipy.signal.sosfilt(sos, y[::-1])[::-1]
    return y[padlen: padlen + x.size]


#: Largest displacement accepted [m]: beyond it squares and powers would overflow long before
#: any physical suspension gets there.
_MAX_DISPLACEMENT = 1e6


def process(
    displacement: Any,
    fs: float,
    *,
    damping: float,
    angle_deg: float = 0.0,
    damping_axis: Literal["vertical", "shock"] = "vertical",
    measured_axis: Literal["vertical", "shock"] = "shock",
    band: tuple[float, float] = DEFAULT_BAND,
    order: int = 4,
    batches: int = 20,
) -> Measurement:
    """Velocity, RMS values and dissipated power from a displacement record (seed §4).

    Parameters
    ----------
    displacement : array_like
        Displacement samples [m] at uniform rate ``fs``.
    fs : float
        Sampling frequency [Hz].
    damping : float
        Damping coefficient [N s/m] (on ``damping_axis``), >= 0.
    angle_deg : float
        Angle θ between the shock absorber and the vertical [deg], in [0, 90).
    damping_axis : {"vertical", "shock"}
        Axis on which ``damping`` is given (see module notes).
    measured_axis : {"vertical", "shock"}
        Whether ``displacement`` is along the shock (corrected by 1/cos θ) or already vertical.
    band : (low, high)
        Band-pass edges [Hz], default (0.1, 100).
    order : int
        Butterworth order (scipy's N), default 4.
    batches : int
        Number of batches of the confidence interval of the mean power.

    Returns
    -------
    Measurement

    Raises
    ------
    ParameterError
        For a record too short for the filter (fewer samples than its padding or shorter than
        one period of the low band edge), non-finite samples, or invalid parameters.
    """
    f = check_number("fs", fs, unit="Hz", description="sampling frequency", positive=True)
    c = check_number("damping", damping, unit="N s/m", description="damping coefficient",
                     nonnegative=True)
    theta = check_number("angle_deg", angle_deg, unit="deg", description="mounting angle")
    if not 0.0 <= theta < 90.0:
        raise ParameterError(f"angle_deg (mounting angle) must be in [0, 90) [deg]; got {theta!r}")
    if damping_axis not in ("vertical", "shock"):
        raise ParameterError(f"damping_axis must be 'vertical' or 'shock'; got {damping_axis!r}")
    if measured_axis not in ("vertical", "shock"):
        raise ParameterError(f"measured_axis must be 'vertical' or 'shock'; got {measured_axis!r}")
    if isinstance(batches, bool) or not isinstance(batches, int) or batches < 2:
        raise ParameterError(f"batches must be an integer >= 2; got {batches!r}")
    d = np.asarray(displacement, dtype=float)
    if d.ndim != 1:
        raise ParameterError(f"displacement must be 1-D; got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        k = int(np.flatnonzero(~np.isfinite(d))[0])
        raise ParameterError(f"displacement sample {k} is not finite: {d[k]!r}")
    if d.size and float(np.max(np.abs(d))) > _MAX_DISPLACEMENT:
        k = int(np.argmax(np.abs(d)))
        raise ParameterError(f"displacement sample {k} is {float(d[k])!r} m: beyond "
                             f"{_MAX_DISPLACEMENT:g} m no suspension moves (wrong unit column?)")
    lo, hi = (check_number(n, b, unit="Hz", description="band edge", positive=True)
              for n, b in zip(("band[0]", "band[1]"), band))
    if not lo < hi:
        raise ParameterError(f"band must be (low, high) with low < high [Hz]; got {band!r}")
    sos, description = _band_filter(f, (lo, hi), order)
    # sosfiltfilt's default padding, and at least one period of the low band edge
    padlen = 3 * (2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()),
                                         int((sos[:, 5] == 0).sum())))
    need = max(padlen + 1, int(math.ceil(f / lo)))
    if d.size < need:
        raise ParameterError(
            f"log too short for the {lo:g} Hz band-pass: {d.size} samples "
            f"({d.size / f:.3g} s at {f:g} Hz); need at least {need} ({need / f:.3g} s, one "
            "period of the low band edge)"
        )
    cos_t = math.cos(math.radians(theta))
    to_vertical = 1.0 / cos_t if measured_axis == "shock" else 1.0
    c_vertical = c * cos_t**2 if damping_axis == "shock" else c
    x = (d - d.mean()) * to_vertical
    # even extension (no DC step at the ends) over three periods of the low band edge, so the
    # start-up transient of the 0.1 Hz edge stays in the padding
    v = _zero_phase(sos, spectral_derivative(x, f),
                    min(d.size - 1, int(math.ceil(3.0 * f / lo))))
    power = c_vertical * v * v
    size = power.size // batches
    if size < 1:
        raise ParameterError(f"cannot cut {power.size} samples into {batches} batches")
    means = power[: size * batches].reshape(batches, size).mean(axis=1)
    half = float(scipy.stats.t.ppf(0.975, batches - 1) * np.std(means, ddof=1)
                 / math.sqrt(batches))
    return Measurement(
        fs=f, angle_deg=theta, damping_vertical=c_vertical,
        displacement=x, velocity=v, power=power,
        displacement_rms_m=float(np.sqrt(np.mean(x * x))),
        velocity_rms_m_s=float(np.sqrt(np.mean(v * v))),
        power_mean_W=float(np.mean(power)),
        power_mean_ci_W=half,
        power_rms_W=float(np.sqrt(np.mean(power * power))),
        power_peak_W=float(np.max(power)),
        velocity_peak_m_s=float(np.max(np.abs(v))),
        displacement_peak_to_peak_m=float(np.ptp(x)),
        filter=description,
        batches=batches,
        warnings=_warnings(f),
    )


def _warnings(fs: float) -> tuple[str, ...]:
    """The warnings of a log sampled at ``fs`` [Hz] (see :data:`LOW_FS_WARNING_HZ`)."""
    if fs >= LOW_FS_WARNING_HZ:
        return ()
    return (f"fs = {fs:g} Hz is below {LOW_FS_WARNING_HZ:g} Hz (10 x a 15 Hz wheel hop): the "
            f"velocity above fs/2 = {fs / 2:g} Hz, the tail of the wheel-hop band, is not in "
            "the log, so the RMS velocity and mean power may read low (a quarter car with an "
            "11 Hz wheel hop: -0.05 % at 100 Hz, -0.5 % at 50 Hz)",)


def combined_power(measurements: Sequence[Measurement], *, batches: int | None = None
                   ) -> tuple[float, float]:
    """Total mean power of several corners [W] and its 95 % batch-means half-width [W].

    The instantaneous powers c_i v_i(t)² of the corners (same sampling, same length: one log)
    are summed and the sum is cut into batches, so the interval accounts for the correlation
    between the corners (the rear wheel meets the front's road).
    """
    if not measurements:
        raise ParameterError("combined_power needs at least one measurement")
    sizes = {m.power.size for m in measurements}
    rates = {m.fs for m in measurements}
    if len(sizes) != 1 or len(rates) != 1:
        raise ParameterError("combined_power needs measurements of one log (same fs and "
                             f"length); got fs {sorted(rates)} Hz, lengths {sorted(sizes)}")
    b = measurements[0].batches if batches is None else batches
    if isinstance(b, bool) or not isinstance(b, int) or b < 2:
        raise ParameterError(f"batches must be an integer >= 2; got {b!r}")
    total = np.sum([m.power for m in measurements], axis=0)
    size = total.size // b
    if size < 1:
        raise ParameterError(f"cannot cut {total.size} samples into {b} batches")
    means = total[: size * b].reshape(b, size).mean(axis=1)
    half = float(scipy.stats.t.ppf(0.975, b - 1) * np.std(means, ddof=1) / math.sqrt(b))
    return float(np.mean(total)), half


#: Length of the stretch of a log shown in the figures [s] (the seed's Figs. 15-17 show seconds).
FIGURE_WINDOW_S = 20.0


def _trace_figure(m: Measurement, y: np.ndarray, name: str, unit: str, scale: float,
                  label: str, title: str, window: float | None, level: float | None = None
                  ) -> Any:
    from .plotting import label_axis, new_figure

    k = m.displacement.size if window is None else min(m.displacement.size,
                                                        max(2, int(round(window * m.fs))))
    fig, ax = new_figure(width=7.0, height=3.2)
    ax.plot(m.time[:k], y[:k] * scale, lw=0.7, color="C0", label=label)
    if level is not None:
        ax.axhline(level * scale, color="C3", ls="--", lw=1.2, label="mean (whole log)")
    label_axis(ax, x=("time", "s"), y=(name, unit))
    total = m.displacement.size / m.fs
    shown = "" if k == m.displacement.size else f"; first {k / m.fs:g} s of {total:g} s"
    ax.set_title(title + shown, fontsize=9)
    # the legend above the axes, beside the title line, never over the trace
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.07), borderaxespad=0.0, fontsize=8)
    return fig


def plot_displacement(m: Measurement, *, window: float | None = FIGURE_WINDOW_S) -> Any:
    """Vertical suspension displacement against time (cf. seed Fig. 15).

    ``window`` [s]: show only the first seconds (None: the whole log); the statistics in the
    legend are those of the whole log.
    """
    return _trace_figure(m, m.displacement, "suspension displacement", "mm", 1e3,
                         f"RMS {1e3 * m.displacement_rms_m:.3g} mm (whole log)",
                         "Suspension displacement, mean removed, 1/cos θ corrected", window)


def plot_velocity(m: Measurement, *, window: float | None = FIGURE_WINDOW_S) -> Any:
    """Filtered vertical suspension velocity against time (cf. seed Fig. 16)."""
    return _trace_figure(m, m.velocity, "suspension velocity", "m/s", 1.0,
                         f"RMS {m.velocity_rms_m_s:.3g} m/s (whole log)",
                         f"Suspension velocity, {m.filter.split(',')[0]}", window)


def displacement_velocity_psd(m: Measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One-sided PSDs of the processed displacement [m²/Hz] and velocity [(m/s)²/Hz].

    Welch's method (Hann window, 50 % overlap, segments of about 20 s, at least 8 of them when
    the log allows), so that ∫ PSD df is the variance of each signal (Parseval).

    Returns
    -------
    frequency_hz, displacement_psd, velocity_psd : numpy.ndarray
    """
    n = m.displacement.size
    nperseg = int(min(n, max(256, min(round(20.0 * m.fs), n // 8))))
    f, p_d = scipy.signal.welch(m.displacement, fs=m.fs, nperseg=nperseg)
    _, p_v = scipy.signal.welch(m.velocity, fs=m.fs, nperseg=nperseg)
    return f, p_d, p_v


def plot_psd(m: Measurement) -> Any:
    """PSDs of the suspension displacement and velocity against frequency (log-log)."""
    from .plotting import label_axis, new_figure

    f, p_d, p_v = displacement_velocity_psd(m)
    keep = f > 0
    fig, (ax_d, ax_v) = new_figure(2, 1, width=7.0, height=2.8, sharex=True)
    ax_d.loglog(f[keep], p_d[keep] * 1e6, lw=0.8, color="C0")
    ax_v.loglog(f[keep], p_v[keep], lw=0.8, color="C1")
    label_axis(ax_d, y=("displacement PSD", "mm²/Hz"))
    label_axis(ax_v, x=("frequency", "Hz"), y=("velocity PSD", "(m/s)²/Hz"))
    ax_d.set_title(f"Suspension displacement and velocity, one-sided PSDs (Welch); fs = "
                   f"{m.fs:g} Hz", fontsize=9)
    return fig


def plot_power(m: Measurement, *, window: float | None = FIGURE_WINDOW_S) -> Any:
    """Instantaneous dissipated power c v² against time (cf. seed Fig. 17)."""
    return _trace_figure(m, m.power, "dissipated power", "W", 1.0,
                         f"c v², mean {m.power_mean_W:.3g} ± {m.power_mean_ci_W:.2g} W (95 %)",
                         f"Instantaneous power, c = {m.damping_vertical:g} N s/m (vertical)",
                         window, level=m.power_mean_W)
