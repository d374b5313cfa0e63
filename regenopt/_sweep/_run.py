"""Running a sweep: chunks of designs evaluated by the batch evaluator, in this process or on
Dask workers, written to a store as they finish; resume; feasibility; non-dominated subset."""

from __future__ import annotations

import itertools
import json
import os
import shutil
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence
from urllib.parse import urlsplit

import numpy as np

from ..errors import ParameterError
from ..indices import index_spec
from ..io import write_json, write_text
from ..uncertainty import worst_is_maximum
from ._spec import (SweepSpec, _model_name, load_sweep, parameter_unit,
                    sweep_spec, to_model)

__all__ = ["sweep", "INSTALL_HINT", "STORE_SUFFIXES"]

#: The one line that says how to get what is missing.
INSTALL_HINT = "pip install 'regenopt[distributed]'"
#: Result formats by suffix of ``out``.
STORE_SUFFIXES = (".zarr", ".nc", ".parquet")
#: Seconds to wait for an existing scheduler.
CONNECT_TIMEOUT = 10.0

_MARKERS = ".regenopt-sweep"


def _require(module: str, what: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ParameterError(f"{what} needs {module}: {INSTALL_HINT}") from None


# ---- the plan: everything a worker needs, picklable --------------------------------------

@dataclass(frozen=True)
class _Plan:
    key: str
    structure: Any
    values: Mapping[str, float]
    varying: tuple[str, ...]
    axis_names: tuple[str, ...]
    axis_values: tuple[np.ndarray, ...]
    sample: Mapping[str, np.ndarray] | None
    design_shape: tuple[int, ...]
    chunk_shape: tuple[int, ...]
    condition_shape: tuple[int, ...]
    q: np.ndarray                    # (C,) nominal q of each condition
    speed: np.ndarray                # (C,)
    vary_speed: bool
    uncertain: Mapping[str, np.ndarray]   # model name -> (S,) draws (nominal not included)
    uncertain_q: np.ndarray | None  # (S, C) road scenarios' q, or None
    n_samples: int                   # S (0: no uncertainty)
    quantile: float
    quantile_suffix: str
    limits: tuple[tuple[str, float, float | None, float | None], ...]
    multi_corner: bool
    objectives: tuple[tuple[str, str], ...] = ()   # (output, "min" | "max")

    @property
    def block_grid(self) -> tuple[int, ...]:
        return tuple(-(-n // c) for n, c in zip(self.design_shape, self.chunk_shape))

    @property
    def n_blocks(self) -> int:
        return int(np.prod(self.block_grid, dtype=np.int64))

    def block_slices(self, k: int) -> tuple[slice, ...]:
        idx = np.unravel_index(k, self.block_grid)
        return tuple(slice(int(i) * c, min((int(i) + 1) * c, n))
                     for i, c, n in zip(idx, self.chunk_shape, self.design_shape))

    def block_designs(self, k: int) -> tuple[tuple[int, ...], dict[str, np.ndarray]]:
        """Shape of block k and its designs as model values, flattened in C order.

        The grid is expanded once, by broadcasting the axes' model values (2 pi/lead taken
        on the axis, not per design: the same numbers), one copy per axis."""
        slices = self.block_slices(k)
        parts = [np.asarray(to_model(name, v[s]), dtype=float)
                 for name, v, s in zip(self.axis_names, self.axis_values, slices)]
        if self.sample is not None:
            parts.append(np.arange(slices[-1].start, slices[-1].stop))
        mesh = np.meshgrid(*parts, indexing="ij", copy=False)
        shape = tuple(len(p) for p in parts)
        out: dict[str, np.ndarray] = {}
        for name, m in zip(self.axis_names, mesh):
            out[_model_name(name)] = m.ravel()
        if self.sample is not None:
            rows = mesh[-1].ravel()
            for name, v in self.sample.items():
                out[_model_name(name)] = np.asarray(to_model(name, v[rows]), dtype=float)
        return shape, out


def chunk_shape(design_shape: Sequence[int], chunk_size: int) -> tuple[int, ...]:
    """Blocks of at most ``chunk_size`` designs: whole trailing dimensions while they fit, then
    a part of the next one, single steps of the leading ones."""
    shape = [1] * len(design_shape)
    prod = 1
    for i in range(len(design_shape) - 1, -1, -1):
        n = design_shape[i]
        if prod * n <= chunk_size:
            shape[i] = n
            prod *= n
        else:
            shape[i] = max(1, chunk_size // prod)
            break
    return tuple(shape)


_EVALUATORS: dict[str, Any] = {}
_LOCK = threading.Lock()


def _evaluator(plan: _Plan) -> Any:
    """The batch evaluator of ``plan``, built once per process (workers keep it)."""
    with _LOCK:
        ev = _EVALUATORS.get(plan.key)
        if ev is None:
            from ..batch import BatchEvaluator

            ev = BatchEvaluator(plan.structure, plan.values, plan.varying)
            _EVALUATORS.clear()
            _EVALUATORS[plan.key] = ev
        return ev


def output_names(plan: _Plan, index_names: Sequence[str]) -> list[str]:
    """Variables of the result, in order: indices, robust statistics, stable, feasible."""
    names = list(index_names)
    if plan.n_samples:
        for name in index_names:
            names += [f"{name}_mean", f"{name}_std", f"{name}_{plan.quantile_suffix}",
                      f"{name}_worst"]
    names.append("stable")
    if plan.limits:
        names.append("feasible")
    return names


#: Evaluations (designs x (uncertain samples + 1)) per call of the batch evaluator inside a
#: block: what bounds the evaluator's working memory in a worker whatever the chunk size.
PIECE = 20000


def evaluate_block(plan: _Plan, k: int) -> tuple[int, dict[str, np.ndarray]]:
    """Every output of block ``k``: arrays of shape block shape + condition shape.

    The evaluator is called on pieces of at most :data:`PIECE` evaluations, whose outputs go
    straight into the block's arrays (allocated once, no concatenation)."""
    ev = _evaluator(plan)
    shape, designs = plan.block_designs(k)
    n = int(np.prod(shape, dtype=np.int64))
    C = plan.q.size
    piece = max(1, PIECE // (plan.n_samples + 1))
    cols: dict[str, np.ndarray] = {}
    for c in range(C):
        for i in range(0, n, piece):
            part = _evaluate_piece(plan, ev, {key: v[i:i + piece] for key, v in
                                              designs.items()}, c)
            for name, x in part.items():
                if name not in cols:
                    cols[name] = np.empty((n, C), dtype=x.dtype)
                cols[name][i:i + piece, c] = x
    return k, {name: x.reshape(shape + plan.condition_shape) for name, x in cols.items()}


def _evaluate_piece(plan: _Plan, ev: Any, designs: Mapping[str, np.ndarray], c: int
                    ) -> dict[str, np.ndarray]:
    """The outputs of some designs at condition c (nominal and uncertainty samples)."""
    n = next(iter(designs.values())).size
    S1 = plan.n_samples + 1
    arrays = {name: np.repeat(v, S1) if S1 > 1 else v for name, v in designs.items()}
    for name, draws in plan.uncertain.items():
        arrays[name] = np.tile(np.concatenate(([plan.values[name]], draws)), n)
    if plan.uncertain_q is not None:
        arrays["q"] = np.tile(np.concatenate(([plan.q[c]], plan.uncertain_q[:, c])), n)
    else:
        arrays["q"] = np.full(n * S1, plan.q[c])
    if plan.vary_speed:
        arrays["speed"] = np.full(n * S1, plan.speed[c])
    res = ev(arrays)
    out: dict[str, np.ndarray] = {}
    for name in ev.index_names:
        v = np.asarray(res.indices[name]).reshape(n, S1)
        out[name] = v[:, 0]
        if plan.n_samples:
            s = v[:, 1:]
            bad = ~np.all(np.isfinite(s), axis=1)
            maximum = worst_is_maximum(name, multi_corner=plan.multi_corner)
            with np.errstate(invalid="ignore"):
                stats = {"mean": s.mean(axis=1), "std": s.std(axis=1, ddof=1),
                         plan.quantile_suffix: np.quantile(s, plan.quantile, axis=1),
                         "worst": s.max(axis=1) if maximum else s.min(axis=1)}
            for stat, x in stats.items():
                x[bad] = np.inf
                out[f"{name}_{stat}"] = x
    out["stable"] = np.asarray(res.stable).reshape(n, S1)[:, 0].copy()
    if plan.limits:
        ok = out["stable"].copy()
        for name, factor, lower, upper in plan.limits:
            x = factor * out[name]
            if upper is not None:
                ok &= x <= upper
            if lower is not None:
                ok &= x >= lower
        out["feasible"] = ok
    return out


@dataclass(frozen=True)
class _StoreTarget:
    """A Zarr store a worker writes its blocks into itself, when it sees the run's token file
    there (a worker on the client's filesystem: a LocalCluster, or a cluster on a shared
    one); any other worker sends its block to the client, which writes it."""

    path: str
    token: str

    @property
    def token_file(self) -> Path:
        return Path(self.path) / _MARKERS / f"run-{self.token}"


class _BlockWriter:
    """Writes a block's variables into a Zarr (format 2) store: block k is one chunk of every
    variable, so each is one chunk file, encoded with the array's own compressor and written
    whole (zarr's ``__setitem__`` costs 1.5 to 3 ms per variable and call here, more than
    evaluating a chunk of 2e4 designs); arrays with filters or Fortran order go through
    zarr. Then the block's marker: a block is complete in the store or counts as absent."""

    def __init__(self, path: Path, names: Sequence[str]) -> None:
        import zarr

        self.path = path
        group = zarr.open_group(str(path), mode="r+", zarr_format=2)
        self.arrays = {n: group[n] for n in names}

    def _chunk_file(self, name: str, array: Any, plan: _Plan, k: int,
                    x: np.ndarray) -> bool:
        meta = array.metadata
        if getattr(meta, "filters", None) or getattr(meta, "order", "C") != "C":
            return False
        full = tuple(array.chunks)
        if x.shape != full:  # an edge chunk: stored at the full chunk shape (format 2)
            padded = np.zeros(full, dtype=array.dtype)
            padded[tuple(slice(0, n) for n in x.shape)] = x
            x = padded
        x = np.ascontiguousarray(x, dtype=array.dtype)
        blob = meta.compressor.encode(x) if meta.compressor is not None else x.tobytes()
        index = tuple(int(i) for i in np.unravel_index(k, plan.block_grid)) + (0,) * (
            len(full) - len(plan.block_grid))
        key = (meta.dimension_separator or ".").join(map(str, index))
        (self.path / name / key).write_bytes(blob)
        return True

    def write(self, plan: _Plan, k: int, data: Mapping[str, np.ndarray]) -> None:
        where = plan.block_slices(k)
        for name, x in data.items():
            array = self.arrays[name]
            if not self._chunk_file(name, array, plan, k, x):
                array[where] = x
        write_text(self.path / _MARKERS / f"block-{k}", "")


_STORES: dict[_StoreTarget, _BlockWriter] = {}


def _store_writer(target: _StoreTarget, names: Sequence[str]) -> _BlockWriter | None:
    """The writer of the store, opened once per process and run; None where this process
    does not see the store."""
    with _LOCK:
        writer = _STORES.get(target)
        if writer is None:
            if not target.token_file.is_file():
                return None
            writer = _BlockWriter(Path(target.path), names)
            _STORES.clear()
            _STORES[target] = writer
        return writer


def run_block(plan: _Plan, k: int, target: _StoreTarget | None = None
              ) -> tuple[int, dict[str, np.ndarray] | None, Any]:
    """A task: block ``k`` evaluated, its non-dominated candidates
    (:func:`block_candidates`), and the block written by this process when it sees
    ``target`` (then ``(k, None, candidates)`` goes back to the client), else returned."""
    k, data = evaluate_block(plan, k)
    candidates = block_candidates(plan, k, data)
    writer = None if target is None else _store_writer(target, list(data))
    if writer is None:
        return k, data, candidates
    writer.write(plan, k, data)
    return k, None, candidates


def make_plan(spec: SweepSpec) -> tuple[_Plan, list[str]]:
    """The plan of ``spec`` and the names of its outputs (builds the evaluator here once:
    every input error shows before any worker starts)."""
    structure = spec.structure()
    values = spec.base_values()
    names = structure.parameter_names()
    varying = [_model_name(n) for n in spec.design_names]
    uncertain: dict[str, np.ndarray] = {}
    uncertain_q = None
    draws = spec.uncertain_draws()
    for u in spec.uncertain:
        if u.name == "road":
            from ..road import Road

            cutoff = spec.conditions[0][1].cutoff
            roads = [Road.iso8608_class(v, cutoff=cutoff) for v in u.values]
            speeds = [v for _, _, v in spec.conditions]
            uncertain_q = np.array([[roads[int(j)].intensity(v) for v in speeds]
                                    for j in draws["road"]])
            continue
        model = _model_name(u.name)
        x = np.asarray(draws[u.name], dtype=float)
        from ._spec import _check_values

        _check_values(f"uncertain parameter {u.name!r} ({u.distribution}, seed "
                      f"{spec.uncertain_seed})", u.name, x)
        uncertain[model] = np.asarray(to_model(u.name, x), dtype=float)
        varying.append(model)
    varying.append("q")
    vary_speed = "speed" in names
    if vary_speed:
        varying.append("speed")
    sample = spec.sample.points() if spec.sample is not None else None
    plan = _Plan(
        key=spec.fingerprint(), structure=structure, values=values, varying=tuple(varying),
        axis_names=tuple(a.name for a in spec.axes),
        axis_values=tuple(np.array(a.values) for a in spec.axes), sample=sample,
        design_shape=spec.design_shape, chunk_shape=chunk_shape(spec.design_shape,
                                                                spec.chunk_size),
        condition_shape=spec.condition_shape,
        q=np.array([road.intensity(v) for _, road, v in spec.conditions]),
        speed=np.array([v for _, _, v in spec.conditions]), vary_speed=vary_speed,
        uncertain=uncertain, uncertain_q=uncertain_q,
        n_samples=spec.uncertain_samples if spec.uncertain else 0, quantile=spec.quantile,
        quantile_suffix=spec.quantile_suffix,
        limits=tuple((lim.output.name, lim.factor, lim.lower, lim.upper)
                     for lim in spec.limits),
        multi_corner=not spec.is_quarter_car,
        objectives=tuple((o.output.name, o.sense) for o in spec.objectives))
    ev = _evaluator(plan)
    return plan, output_names(plan, ev.index_names)


# ---- the Dataset's layout ----------------------------------------------------------------

def _attrs_of(name: str, plan: _Plan) -> dict[str, Any]:
    if name == "stable":
        return {"units": "-", "long_name": "asymptotically stable (nominal design)"}
    if name == "feasible":
        return {"units": "-", "long_name": "stable and within every limit: " + "; ".join(
            f"{lo} <= " * (lo is not None) + (f"{f:g}*" if f != 1 else "") + n +
            (f" <= {up}" if up is not None else "") for n, f, lo, up in plan.limits)}
    if name == "pareto":
        return {"units": "-", "long_name": "non-dominated among the feasible designs of its "
                                           "condition"}
    base, stat = name, None
    for s in ("mean", "std", plan.quantile_suffix, "worst"):
        if plan.n_samples and name.endswith("_" + s):
            base, stat = name[: -len(s) - 1], s
            break
    spec = index_spec(base, multi_corner=plan.multi_corner)
    attrs = {"units": spec.unit, "long_name": spec.label}
    if stat is not None:
        attrs["long_name"] = f"{spec.label}, {stat} over {plan.n_samples} uncertainty samples"
        attrs["robust_statistic"] = stat
        if stat == plan.quantile_suffix:
            attrs["quantile"] = plan.quantile
    return attrs


def _coords(spec: SweepSpec, plan: _Plan) -> dict[str, Any]:
    coords: dict[str, Any] = {}
    for a in spec.axes:
        coords[a.name] = (a.name, np.array(a.values), {"units": a.unit, "scale": a.scale})
    if spec.sample is not None:
        coords["design"] = ("design", np.arange(spec.sample.n))
        for name, v in (plan.sample or {}).items():
            coords[name] = ("design", v, {"units": parameter_unit(name)})
    coords.update(spec.condition_coords)
    draws = spec.uncertain_draws()
    for u in spec.uncertain:
        x = draws[u.name]
        if u.name == "road":
            x = np.array([u.values[int(j)] for j in x], dtype=object)
        coords[f"uncertain_{u.name}"] = ("sample", x, {
            "units": "-" if u.name == "road" else parameter_unit(u.name),
            "distribution": json.dumps(u.describe())})
    return coords


def _dataset_attrs(spec: SweepSpec, complete: bool) -> dict[str, Any]:
    from .. import __version__

    desc = spec.description()
    conventions = sorted({road.convention for _, road, _ in spec.conditions})
    return {
        "title": f"regenopt sweep {spec.name}",
        "regenopt_version": __version__,
        "sweep_fingerprint": spec.fingerprint(),
        "sweep_status": "complete" if complete else "running",
        "road_convention": ", ".join(conventions),
        "road_intensity": "q = road.intensity(speed) [m^2/s] per condition (coordinate q)",
        "weighting": spec.weighting,
        "vehicle": desc["vehicle"],
        "suspension": json.dumps(desc["suspension"]),
        "conditions": json.dumps(desc["conditions"]),
        "chunk_size": spec.chunk_size,
        "limits": "; ".join(desc["limits"]),
        "objectives": "; ".join(desc["objectives"]),
        "uncertain": json.dumps(desc["uncertain"]),
        "uncertain_samples": desc["uncertain_samples"],
        "uncertain_seed": spec.uncertain_seed,
        "sample": json.dumps(desc["sample"]),
        "sweep_file": spec.source or json.dumps(desc),
    }


def _dims(spec: SweepSpec) -> tuple[str, ...]:
    return spec.design_dims + spec.condition_dims


def _non_dim_coords(spec: SweepSpec, coords: Mapping[str, Any]) -> str:
    dims = set(_dims(spec))
    return " ".join(k for k, v in coords.items()
                    if k not in dims and isinstance(v, tuple) and not str(k).startswith(
                        "uncertain_"))


# ---- stores --------------------------------------------------------------------------------

class _MemorySink:
    """All outputs in numpy arrays (``out=None``; also the end of .nc and .parquet runs)."""

    def __init__(self, spec: SweepSpec, plan: _Plan, names: Sequence[str]) -> None:
        self.spec, self.plan, self.names = spec, plan, list(names)
        shape = spec.design_shape + spec.condition_shape
        self.arrays = {n: (np.zeros(shape, dtype=bool) if n in ("stable", "feasible")
                           else np.full(shape, np.nan)) for n in self.names}
        self.finished: set[int] = set()

    def missing(self) -> list[int]:
        return [k for k in range(self.plan.n_blocks) if k not in self.finished]

    def write(self, k: int, data: Mapping[str, np.ndarray]) -> None:
        where = self.plan.block_slices(k)
        for name, x in data.items():
            self.arrays[name][where] = x
        self.finished.add(k)

    def read(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def add(self, name: str, x: np.ndarray) -> None:
        self.arrays[name] = x
        self.names.append(name)

    def dataset(self) -> Any:
        import xarray as xr

        coords = _coords(self.spec, self.plan)
        dims = _dims(self.spec)
        return xr.Dataset({n: (dims, self.arrays[n], _attrs_of(n, self.plan))
                           for n in self.names}, coords=coords,
                          attrs=_dataset_attrs(self.spec, True))

    def finish(self) -> Any:
        return self.dataset()


def _is_sweep_attrs(attrs: Mapping[str, Any]) -> bool:
    return "sweep_fingerprint" in attrs


class _ZarrSink:
    """A Zarr store (format 2) written block by block; a marker file per finished block."""

    def __init__(self, path: Path, spec: SweepSpec, plan: _Plan, names: Sequence[str]) -> None:
        self.zarr = _require("zarr", "a .zarr result")
        _require("xarray", "a sweep result")
        self.path, self.spec, self.plan, self.names = path, spec, plan, list(names)
        self.fingerprint = spec.fingerprint()
        self.complete = False
        if path.exists():
            self._check_existing()
        else:
            self._create()
        self.group = self.zarr.open_group(str(path), mode="r+", zarr_format=2)
        self.writer = _BlockWriter(path, self.names)
        self._target: _StoreTarget | None = None
        for stale in (path / _MARKERS).glob("run-*"):  # tokens of interrupted runs
            stale.unlink(missing_ok=True)

    def _check_existing(self) -> None:
        path = self.path
        if not path.is_dir():
            raise ParameterError(f"--out {str(path)!r} exists and is not a directory (a .zarr "
                                 "store is one); choose another path or remove it")
        if not any(path.iterdir()):
            path.rmdir()
            self._create()
            return
        attrs_file = path / ".zattrs"
        try:
            attrs = json.loads(attrs_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            attrs = {}
        self.complete = attrs.get("sweep_status") == "complete"
        if not _is_sweep_attrs(attrs) or not (self.complete or (path / _MARKERS).is_dir()):
            raise ParameterError(f"--out {str(path)!r} exists and is not a regenopt sweep store;"
                                 " choose another path or remove it")
        if attrs["sweep_fingerprint"] != self.fingerprint:
            raise ParameterError(
                f"--out {str(path)!r} holds another sweep (fingerprint "
                f"{attrs['sweep_fingerprint']}, this one {self.fingerprint}: a different sweep "
                "file or regenopt version); choose another path or remove it to start again")

    def _create(self) -> None:
        import xarray as xr

        tmp = self.path.with_name(self.path.name + ".creating")
        if tmp.exists():
            shutil.rmtree(tmp)
        coords = _coords(self.spec, self.plan)
        xr.Dataset(coords=coords, attrs=_dataset_attrs(self.spec, False)).to_zarr(
            str(tmp), mode="w", zarr_format=2, consolidated=False)
        group = self.zarr.open_group(str(tmp), mode="r+", zarr_format=2)
        dims = list(_dims(self.spec))
        chunks = self.plan.chunk_shape + self.spec.condition_shape
        shape = self.spec.design_shape + self.spec.condition_shape
        extra = _non_dim_coords(self.spec, coords)
        for name in self.names:
            self._array(group, name, shape, chunks, dims, extra)
        (tmp / _MARKERS).mkdir()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp, self.path)

    def _array(self, group: Any, name: str, shape: Any, chunks: Any, dims: list[str],
               extra: str) -> Any:
        flag = name in ("stable", "feasible", "pareto")
        attrs = {"_ARRAY_DIMENSIONS": dims, **_attrs_of(name, self.plan)}
        if extra:
            attrs["coordinates"] = extra
        return group.create_array(name, shape=shape, chunks=chunks,
                                  dtype="bool" if flag else "float64",
                                  fill_value=None if flag else np.nan, attributes=attrs)

    def missing(self) -> list[int]:
        if self.complete:
            return []
        done = {p.name for p in (self.path / _MARKERS).iterdir()}
        return [k for k in range(self.plan.n_blocks) if f"block-{k}" not in done]

    def target(self) -> _StoreTarget:
        """Where workers that see this store write their blocks themselves (a token file of
        this run, removed with the markers when the sweep is complete)."""
        if self._target is None:
            import uuid

            self._target = _StoreTarget(str(self.path.resolve()), uuid.uuid4().hex)
            write_text(self._target.token_file, "")
        return self._target

    def write(self, k: int, data: Mapping[str, np.ndarray] | None) -> None:
        if data is not None:  # else written, with its marker, by the worker (run_block)
            self.writer.write(self.plan, k, data)

    def read(self, name: str) -> np.ndarray:
        return np.asarray(self.group[name][...])

    def add(self, name: str, x: np.ndarray) -> None:
        dims = list(_dims(self.spec))
        if name in self.group:
            arr = self.group[name]
        else:
            arr = self._array(self.group, name, x.shape,
                              self.plan.chunk_shape + self.spec.condition_shape, dims,
                              _non_dim_coords(self.spec, _coords(self.spec, self.plan)))
        arr[...] = x

    def finish(self) -> Any:
        import xarray as xr

        self.group.attrs.update({"sweep_status": "complete"})
        shutil.rmtree(self.path / _MARKERS, ignore_errors=True)  # complete: no markers needed
        self.complete = True
        self.zarr.consolidate_metadata(str(self.path), zarr_format=2)
        return xr.open_zarr(str(self.path), consolidated=True)


class _PartsSink(_MemorySink):
    """Blocks as ``.npz`` files in ``OUT.parts/`` (resume); the file written whole at the end."""

    def __init__(self, path: Path, spec: SweepSpec, plan: _Plan, names: Sequence[str]) -> None:
        super().__init__(spec, plan, names)
        self.path = path
        self.parts = path.with_name(path.name + ".parts")
        self.fingerprint = spec.fingerprint()
        if path.suffix == ".parquet":
            _require("pyarrow", "a .parquet result")
        if path.is_dir():
            raise ParameterError(f"--out {str(path)!r} is a directory; a {path.suffix} result "
                                 "is one file")
        self.complete = None
        if path.exists():
            if _stored_fingerprint(path) != self.fingerprint:
                raise ParameterError(f"--out {str(path)!r} exists and is not the result of this"
                                     " sweep; choose another path or remove it")
            self.complete = path
            return
        head = self.parts / "sweep.json"
        if self.parts.exists():
            try:
                old = json.loads(head.read_text(encoding="utf-8")).get("sweep_fingerprint")
            except (OSError, ValueError):
                old = None
            if old is None:
                raise ParameterError(f"{str(self.parts)!r} exists and is not the parts folder "
                                     "of a regenopt sweep; remove it")
            if old != self.fingerprint:
                raise ParameterError(f"{str(self.parts)!r} holds the parts of another sweep "
                                     f"(fingerprint {old}); remove it to start again")
            for p in self.parts.glob("block-*.npz"):
                k = int(p.stem.split("-")[1])
                with np.load(p) as z:
                    super().write(k, {n: z[n] for n in z.files})
        else:
            self.parts.mkdir(parents=True)
            write_json(head, {"sweep_fingerprint": self.fingerprint})

    def missing(self) -> list[int]:
        return [] if self.complete else super().missing()

    def add(self, name: str, x: np.ndarray) -> None:
        if not self.complete:
            super().add(name, x)

    def write(self, k: int, data: Mapping[str, np.ndarray]) -> None:
        super().write(k, data)
        tmp = self.parts / f".block-{k}.tmp.npz"
        np.savez(tmp, **data)
        os.replace(tmp, self.parts / f"block-{k}.npz")

    def read(self, name: str) -> np.ndarray:
        if self.complete:
            return np.asarray(_open_file(self.complete)[name].values)
        return super().read(name)

    def finish(self) -> Any:
        if self.complete:
            return _open_file(self.complete)
        ds = self.dataset()
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        if self.path.suffix == ".nc":
            ds.to_netcdf(tmp, engine=_netcdf_engine())
        else:
            flat = ds.drop_vars([k for k in ds.coords if str(k).startswith("uncertain_")])
            frame = flat.to_dataframe().reset_index()
            frame.to_parquet(tmp, index=False)
            write_json(self.path.with_suffix(".json"), {
                "file": self.path.name, "columns": list(frame.columns), "rows": len(frame),
                "dims": list(flat.dims),
                "units": {k: str(v.attrs.get("units", "")) for k, v in flat.variables.items()},
                "attrs": dict(ds.attrs)})
        os.replace(tmp, self.path)
        shutil.rmtree(self.parts)
        return ds


def _open_file(path: Path) -> Any:
    """A finished .nc result (lazy) or .parquet result (as a Dataset, from its table)."""
    import xarray as xr

    if path.suffix == ".nc":
        return xr.open_dataset(path, engine=_netcdf_engine())
    import pandas as pd

    side = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
    frame = pd.read_parquet(path)
    dims = [d for d in side.get("dims", [])]
    ds = xr.Dataset.from_dataframe(frame.set_index(dims)) if dims else frame.to_xarray()
    ds.attrs.update(side.get("attrs", {}))
    return ds


def _stored_fingerprint(path: Path) -> str | None:
    """The fingerprint of a finished .nc or .parquet result (None if it is none)."""
    try:
        if path.suffix == ".nc":
            import xarray as xr

            with xr.open_dataset(path, engine=_netcdf_engine()) as ds:
                return ds.attrs.get("sweep_fingerprint")
        side = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
        return side.get("attrs", {}).get("sweep_fingerprint")
    except (OSError, ValueError, KeyError):
        return None


def _netcdf_engine() -> str:
    import importlib.util

    for engine, module in (("netcdf4", "netCDF4"), ("h5netcdf", "h5netcdf")):
        if importlib.util.find_spec(module) is not None:
            return engine
    return "scipy"  # NetCDF 3, from scipy (a dependency)


def _sink(out: str | Path | None, spec: SweepSpec, plan: _Plan, names: Sequence[str]) -> Any:
    _require("xarray", "a sweep result (xarray.Dataset)")
    if out is None:
        return _MemorySink(spec, plan, names)
    path = Path(out)
    if path.suffix not in STORE_SUFFIXES:
        raise ParameterError(f"--out {str(path)!r}: the result format comes from the suffix: "
                             f"{', '.join(STORE_SUFFIXES)}; got {path.suffix or 'none'!r}")
    if path.suffix == ".zarr":
        return _ZarrSink(path, spec, plan, names)
    return _PartsSink(path, spec, plan, names)


# ---- the non-dominated subset --------------------------------------------------------------

#: Points compared at once by the O(n^2) filter
#: (:func:`regenopt.optimize.front.nondominated_mask`).
_SIEVE = 2048


def nondominated(P: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``P`` (n, m; all minimised) that no row dominates.

    The same set as :func:`regenopt.optimize.front.nondominated_mask` gives on all rows: for
    two objectives by one sort (:func:`_nondominated_2d`, exact, O(n log n); the mask's
    O(k^2) pass over the k front points took 1.6 s for the 4000-point front of 2e6 designs);
    for more, rows dominated by a few non-dominated pivots (the minimisers of positively
    weighted sums and the non-dominated rows of an evenly spaced subset) are dropped first,
    which is exact by transitivity of dominance, and the mask decides on the rest.
    """
    from ..optimize.front import nondominated_mask

    if P.shape[1] == 2:
        return _nondominated_2d(P)
    idx = np.arange(P.shape[0])
    m = P.shape[1]
    weights = np.vstack([np.eye(m), np.full((1, m), 1.0 / m),
                         np.random.default_rng(0).dirichlet(np.ones(m), 16)])
    while idx.size > _SIEVE:
        Q = P[idx]
        span = np.ptp(Q, axis=0)
        scaled = (Q - Q.min(axis=0)) / np.where(span > 0, span, 1.0)
        pivots = {int(np.argmin(scaled @ w)) for w in weights}
        subset = np.linspace(0, idx.size - 1, _SIEVE // 2).astype(int)
        cand = np.unique(np.concatenate([subset, sorted(pivots)]))
        front = cand[nondominated_mask(Q[cand])]
        keep = np.ones(idx.size, dtype=bool)
        for f in front:
            keep &= ~(np.all(Q[f] <= Q, axis=1) & np.any(Q[f] < Q, axis=1))
        if keep.all():
            break
        idx = idx[keep]
    return idx[nondominated_mask(P[idx])]


def _nondominated_2d(P: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``P`` (n, 2), exactly, in O(n log n).

    Sorted by the first objective (ties by the second), row b is dominated iff a row with a
    smaller first objective has a second one <= b's, or a row with the same first objective
    has a smaller second one; exact duplicates do not dominate each other.
    """
    order = np.lexsort((P[:, 1], P[:, 0]))
    f1, f2 = P[order, 0], P[order, 1]
    running = np.minimum.accumulate(f2)
    start = np.ones(f1.size, dtype=bool)
    start[1:] = f1[1:] != f1[:-1]
    first = np.maximum.accumulate(np.where(start, np.arange(f1.size), 0))  # run of equal f1
    before = np.where(first > 0, running[np.maximum(first - 1, 0)], np.inf)
    dominated = (before <= f2) | (f2[first] < f2)
    return np.sort(order[~dominated])


def _pareto_inputs(read: Callable[[str], np.ndarray], plan: _Plan, n: int
                   ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Which of n designs x C conditions take part (stable, feasible, finite objectives) and
    the objectives as minimised columns, each (n, C)."""
    C = int(np.prod(plan.condition_shape))
    ok = np.array(read("stable"), dtype=bool).reshape(n, C)
    if plan.limits:
        ok &= np.asarray(read("feasible")).reshape(n, C)
    cols = []
    for name, sense in plan.objectives:
        x = np.asarray(read(name)).reshape(n, C)
        cols.append(x if sense == "min" else -x)
        ok &= np.isfinite(x)
    return ok, cols


def _front(ok: np.ndarray, cols: Sequence[np.ndarray], c: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Rows (of ok) non-dominated among the rows taking part at condition c, and their
    objective values (k, m)."""
    rows = np.flatnonzero(ok[:, c])
    P = np.column_stack([x[rows, c] for x in cols]) if rows.size else np.empty((0, len(cols)))
    keep = nondominated(P) if rows.size else np.zeros(0, dtype=np.int64)
    return rows[keep], P[keep]


def block_candidates(plan: _Plan, k: int, data: Mapping[str, np.ndarray]
                     ) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Per condition, the designs of block ``k`` non-dominated within the block (flat design
    indices of the sweep) and their objectives: the sweep's non-dominated set is the
    non-dominated subset of the union of these (a design non-dominated in the sweep is so in
    its block; one dominated is dominated by a non-dominated one, by transitivity). None
    without objectives."""
    if not plan.objectives:
        return None
    slices = plan.block_slices(k)
    shape = tuple(s.stop - s.start for s in slices)
    ok, cols = _pareto_inputs(data.__getitem__, plan, int(np.prod(shape, dtype=np.int64)))
    out = []
    for c in range(ok.shape[1]):
        rows, P = _front(ok, cols, c)
        local = np.unravel_index(rows, shape)
        flat = np.ravel_multi_index(tuple(i + s.start for i, s in zip(local, slices)),
                                    plan.design_shape)
        out.append((flat.astype(np.int64), P))
    return out


def merge_candidates(plan: _Plan, candidates: Sequence[Sequence[tuple[np.ndarray, np.ndarray]]]
                     ) -> np.ndarray:
    """The ``pareto`` flags (design shape + condition shape) from every block's
    :func:`block_candidates`."""
    n = int(np.prod(plan.design_shape, dtype=np.int64))
    C = int(np.prod(plan.condition_shape))
    flags = np.zeros((n, C), dtype=bool)
    for c in range(C):
        flat = np.concatenate([b[c][0] for b in candidates])
        P = np.concatenate([b[c][1] for b in candidates])
        if flat.size:
            flags[flat[nondominated(P)], c] = True
    return flags.reshape(plan.design_shape + plan.condition_shape)


def pareto_flags(sink: Any, plan: _Plan) -> np.ndarray:
    """Whether each design is non-dominated among the feasible stable designs of its
    condition, for the objectives of the sweep, from the values in ``sink``."""
    n = int(np.prod(plan.design_shape, dtype=np.int64))
    ok, cols = _pareto_inputs(sink.read, plan, n)
    flags = np.zeros(ok.shape, dtype=bool)
    for c in range(ok.shape[1]):
        flags[_front(ok, cols, c)[0], c] = True
    return flags.reshape(plan.design_shape + plan.condition_shape)


# ---- execution -----------------------------------------------------------------------------

def _probe(address: str, timeout: float) -> None:
    """Fail fast, naming the address, when nothing listens there."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "") or parts.hostname is None:
        return
    try:
        port = parts.port or 8786
    except ValueError:
        raise ParameterError(f"scheduler address {address!r} has no valid port") from None
    try:
        socket.create_connection((parts.hostname, port), timeout=timeout).close()
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ParameterError(f"cannot reach the Dask scheduler at {address!r} within "
                             f"{timeout:g} s ({reason})") from None


def _connect(address: str, timeout: float) -> Any:
    distributed = _require("distributed", "a Dask scheduler")
    _probe(address, timeout)
    try:
        return distributed.Client(address, timeout=f"{timeout}s")
    except (OSError, TimeoutError) as exc:
        raise ParameterError(f"cannot reach the Dask scheduler at {address!r} within "
                             f"{timeout:g} s ({exc})") from None


#: glibc malloc settings of the worker processes of a LocalCluster the sweep starts: Dask's
#: default ``MALLOC_TRIM_THRESHOLD_=65536`` (``distributed.nanny.pre-spawn-environ``) turns
#: off glibc's adaptive mmap threshold, so every array above 128 KiB of a chunk is a fresh
#: mmap, page-faulted and unmapped again: a worker took 1.7x the time of the same chunks in
#: this process, a third of it system time (measured, 4e6 designs, one worker: 5.6-6.3 s vs
#: 3.1-3.7 s with these values, 2.7-2.8 s in process). Arrays below 64 MiB come from the heap
#: and up to 128 MiB of freed heap stays with the worker; its peak memory is still bounded by
#: the chunk (docs/benchmarks.md).
WORKER_MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": 1 << 26, "MALLOC_TRIM_THRESHOLD_": 1 << 27}


def local_cluster(n_workers: int, threads_per_worker: int = 1, *, processes: bool = True
                  ) -> Any:
    """A ``distributed.LocalCluster`` for a sweep: worker processes with
    :data:`WORKER_MALLOC_ENV` on top of Dask's own pre-spawn environment (Dask reads it when a
    nanny is created, so the setting is scoped to the construction of this cluster)."""
    import dask
    import distributed

    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", default={}),
               **WORKER_MALLOC_ENV}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        return distributed.LocalCluster(n_workers=n_workers,
                                        threads_per_worker=threads_per_worker,
                                        processes=processes, dashboard_address=":0")


def _run_serial(plan: _Plan, todo: Sequence[int], done: Callable[..., None]) -> None:
    for k in todo:
        done(*run_block(plan, k))


def _run_dask(client: Any, plan: _Plan, todo: Sequence[int],
              done: Callable[..., None], target: _StoreTarget | None = None) -> None:
    from distributed import as_completed

    threads = sum(client.nthreads().values()) or 1
    remote = client.scatter(plan, broadcast=True, hash=False)
    pending = iter(todo)

    def submit(k: int) -> Any:
        return client.submit(run_block, remote, k, target, pure=False, retries=2)

    live = {submit(k) for k in itertools.islice(pending, 2 * threads + 2)}
    queue = as_completed(list(live))
    try:
        for future in queue:
            k, data, candidates = future.result()
            live.discard(future)
            future.release()
            done(k, data, candidates)
            nxt = next(pending, None)
            if nxt is not None:
                new = submit(nxt)
                live.add(new)
                queue.add(new)
    finally:
        if live:  # an error or Ctrl-C: the store keeps the finished chunks
            client.cancel(list(live))


def sweep(spec: SweepSpec | str | Path | Mapping[str, Any], out: str | Path | None = None, *,
          workers: int | None = None, threads_per_worker: int | None = None,
          scheduler: str | None = None, client: Any = None, processes: bool = True,
          progress: Callable[[int, int, str], None] | None = None,
          log: Callable[[str], None] | None = None) -> Any:
    """Every index of the registry for every design x condition of a sweep, as a Dataset.

    Parameters
    ----------
    spec : SweepSpec, path of a sweep file, or mapping
        The sweep (:func:`regenopt.load_sweep`; a mapping holds the keys of ``[sweep]``).
    out : path, optional
        ``RESULT.zarr`` (written chunk by chunk as chunks finish), ``RESULT.nc`` (NetCDF,
        written whole at the end) or ``RESULT.parquet`` (a flat table, with a sidecar
        ``RESULT.json``). Rerunning with the same ``out`` computes only the missing chunks.
        None: in memory only.
    workers : int, optional
        Dask workers of a new ``distributed.LocalCluster`` (default: one per core); ``0``
        evaluates the chunks in this process, without Dask.
    threads_per_worker : int, optional
        Threads of each worker (default 1).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:8786``); refused with one line
        naming it when nothing answers within 10 s.
    client : distributed.Client, optional
        An existing client to run on (overrides ``workers`` and ``scheduler``).
    processes : bool, optional
        Worker processes (default) or threads of this process for a new LocalCluster.
    progress : callable, optional
        ``progress(done, total, text)`` after each chunk (``text`` has the ETA).
    log : callable, optional
        Receives one-line notes (how the chunks run, what is resumed).

    Returns
    -------
    xarray.Dataset
        Dimensions: one per grid axis (coordinates in SI units), ``design`` for a sample, then
        ``road`` and ``speed`` [m/s] (or ``condition`` for a mix file); one variable per index
        (names of ``regenopt evaluate --json``, ``units`` in attrs), robust statistics
        (``<index>_mean``, ``_std``, ``_q90``, ``_worst``) when parameters are uncertain,
        ``stable``, ``feasible`` (with limits) and ``pareto`` (with objectives); provenance
        in the attrs. Identical, bit for bit, however the chunks were run or resumed.

    Raises
    ------
    ParameterError
        For every error in the sweep, an ``out`` that is not a sweep store of this sweep, an
        unreachable scheduler, or a missing optional package (naming the extra).
    """
    if isinstance(spec, (str, Path)):
        spec = load_sweep(spec)
    elif isinstance(spec, Mapping):
        spec = sweep_spec(**spec)
    say = log or (lambda message: None)
    own = None
    if client is None and scheduler and workers != 0:  # before any work: fail fast
        client = own = _connect(scheduler, CONNECT_TIMEOUT)
    try:
        return _sweep(spec, out, client, workers, threads_per_worker, processes, progress,
                      say)
    finally:
        if own is not None:
            own.close()


def _sweep(spec: SweepSpec, out: str | Path | None, client: Any, workers: int | None,
           threads_per_worker: int | None, processes: bool,
           progress: Callable[[int, int, str], None] | None, say: Callable[[str], None]
           ) -> Any:
    plan, names = make_plan(spec)
    sink = _sink(out, spec, plan, names)
    todo = sink.missing()
    total = plan.n_blocks
    if not todo:
        say(f"complete: all {total} chunks are in {str(out)!r}")
    elif len(todo) < total:
        say(f"resuming: {total - len(todo)} of {total} chunks are in {str(out)!r}")
    t0 = time.perf_counter()
    count = [total - len(todo)]

    candidates: dict[int, Any] = {}

    def done(k: int, data: Mapping[str, np.ndarray] | None, front: Any) -> None:
        sink.write(k, data)
        candidates[k] = front
        count[0] += 1
        if progress is not None:
            new = count[0] - (total - len(todo))
            rate = (time.perf_counter() - t0) / max(new, 1)
            progress(count[0], total, f"ETA {rate * (total - count[0]):.0f} s")

    if todo:
        own = None
        if client is None and workers != 0:
            try:
                import distributed
            except ImportError:
                distributed = None
            if distributed is None:
                say(f"dask.distributed is not installed: the {len(todo)} chunks run in this "
                    f"process ({INSTALL_HINT} for parallel workers)")
            else:
                cluster = local_cluster(workers or os.cpu_count() or 1,
                                        threads_per_worker or 1, processes=processes)
                client = distributed.Client(cluster)
                own = client
        try:
            if client is None:
                _run_serial(plan, todo, done)
            else:
                say(f"{len(todo)} chunks of up to {spec.chunk_size} designs on "
                    f"{len(client.nthreads())} Dask workers")
                _run_dask(client, plan, todo, done,
                          sink.target() if isinstance(sink, _ZarrSink) else None)
        finally:
            if own is not None:
                cluster = getattr(own, "cluster", None)
                own.close()
                if cluster is not None:
                    cluster.close()
    if spec.objectives:
        if len(candidates) == total:  # every block's candidates from this run: merge them
            sink.add("pareto", merge_candidates(plan, [candidates[k] for k in range(total)]))
        else:  # blocks of an earlier run: from the stored values
            sink.add("pareto", pareto_flags(sink, plan))
    return sink.finish()
