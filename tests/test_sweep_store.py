"""regenopt.sweep internals that make it fast: whole Zarr chunk files (edge chunks included),
the non-dominated subset merged from per-block fronts, the q check of the batch evaluator."""

from __future__ import annotations

import numpy as np
import pytest

import regenopt as ro

xr = pytest.importorskip("xarray")
pytest.importorskip("zarr")

# 5 x 3 designs in chunks of 6: blocks of 2 x 3, the last one a single row (an edge chunk
# stored padded to the full chunk shape); two speeds
EDGE = {"transducer": "ref-ballscrew", "roads": ["C"], "speeds_mph": [30, 60],
        "chunk_size": 6,
        "axes": {"R_e": {"start": 1.0, "stop": 40.0, "num": 5, "scale": "log"},
                 "lead": {"values": [0.005, 0.01, 0.02]}},
        "limits": [{"index": "stroke_rms_m", "factor": 3.0, "upper": 0.02}],
        "objectives": [{"index": "comfort_weighted_rms_m_s2"},
                       {"index": "power_electrical_W"}]}


def bits(x: np.ndarray) -> list:
    x = np.asarray(x)
    return x.view(np.uint64).tolist() if x.dtype.kind == "f" else x.tolist()


def test_chunk_files_hold_what_the_memory_run_holds(tmp_path):
    # the in-memory result never goes through the store: a second path to the same numbers
    mem = ro.sweep(EDGE, workers=0)
    store = ro.sweep(EDGE, tmp_path / "edge.zarr", workers=0).load()
    assert store["power_electrical_W"].encoding["chunks"] == (2, 3, 1, 2)
    for name in mem.data_vars:
        assert bits(store[name].values) == bits(mem[name].values), name
    # zarr's own reader sees every chunk, the padded edge chunk cut to the array's shape
    import zarr

    group = zarr.open_group(str(tmp_path / "edge.zarr"), mode="r")
    assert group["handling_rms"].shape == (5, 3, 1, 2)
    assert bits(group["handling_rms"][4]) == bits(mem["handling_rms"].values[4])
    # and the value of one edge-chunk design is the single-design evaluation
    car, tr = ro.get_vehicle("zuo2013-midsize"), ro.get_transducer("ref-ballscrew")
    R_e = float(mem.R_e[4])
    t = ro.Transducer.from_lead(lead=0.02, k_e=tr.k_e, k_t=tr.k_t, R=tr.R, R_e=R_e, L=tr.L,
                                J=tr.J, c_p=tr.c_p, c_0=tr.c_0)
    ref = ro.evaluate(car, t, ro.Road.iso8608_class("C"), ro.mph(60))
    got = float(store["power_electrical_W"].isel(R_e=4, lead=2, road=0, speed=1))
    assert got == pytest.approx(ref.power_electrical_W, rel=1e-10)


def test_merged_block_fronts_equal_the_filter_on_all_designs(tmp_path):
    # three objectives (one maximised) over 20 blocks: the merge of the per-block fronts
    # against regenopt.optimize's O(n^2) filter on every feasible design of each condition
    from regenopt.optimize import nondominated_mask

    spec = {"transducer": "ref-ballscrew", "roads": ["B", "D"], "speeds_mph": [45],
            "chunk_size": 30,
            "axes": {"R_e": {"start": 0.5, "stop": 50.0, "num": 20, "scale": "log"},
                     "lead": {"start": 0.005, "stop": 0.02, "num": 6},
                     "k2": {"values": [15e3, 20e3, 30e3, 40e3, 60e3]}},
            "objectives": [{"index": "comfort_weighted_rms_m_s2"},
                           {"index": "power_electrical_W"},
                           {"index": "stroke_rms_m"}]}
    ds = ro.sweep(spec, workers=0)
    assert ds.attrs["chunk_size"] == 30
    total = 0
    for r in range(2):
        cell = ds.isel(road=r, speed=0)
        ok = cell.stable.values.ravel()
        P = np.column_stack([cell.comfort_weighted_rms_m_s2.values.ravel()[ok],
                             -cell.power_electrical_W.values.ravel()[ok],
                             cell.stroke_rms_m.values.ravel()[ok]])
        expected = np.zeros(ok.size, dtype=bool)
        expected[np.flatnonzero(ok)[nondominated_mask(P)]] = True
        assert np.array_equal(cell.pareto.values.ravel(), expected)
        total += int(expected.sum())
    assert total > 20
    # a resumed store takes the other path (the flags from the stored values): the same
    out = tmp_path / "front.zarr"

    class Stop(Exception):
        pass

    def interrupt(done, total, text):
        if done == 7:
            raise Stop

    with pytest.raises(Stop):
        ro.sweep(spec, out, workers=0, progress=interrupt)
    resumed = ro.sweep(spec, out, workers=0).load()
    assert np.array_equal(resumed.pareto.values, ds.pareto.values)


def test_q_checked_once_per_distinct_value():
    # the batch evaluator refuses a q below regenopt.road.INTENSITY_MIN (1e-200), naming the
    # first such value in design order, among 10^5 equal ones
    from regenopt.batch import BatchEvaluator
    from regenopt.errors import ParameterError
    from regenopt.model import model_parameters, model_structure

    car, tr = ro.get_vehicle("zuo2013-midsize"), ro.get_transducer("ref-ballscrew")
    road = ro.Road.iso8608_class("C")
    structure = model_structure(car, tr.with_load(5.0), road, "iso2631")
    ev = BatchEvaluator(structure, model_parameters(car, tr.with_load(5.0), road, 20.0),
                        ("R_e", "q"), backend="replay")
    q = np.full(100000, road.intensity(20.0))
    q[70000] = 1e-250
    q[80000] = 1e-300
    with pytest.raises(ParameterError, match=r"q \(road intensity\) must be >= .*; got 1e-250"):
        ev({"R_e": np.full(q.size, 5.0), "q": q})


def test_a_worker_that_does_not_see_the_store_sends_its_block(tmp_path):
    # run_block writes only where it finds the run's token file; elsewhere (a worker on
    # another machine) the block goes back to the client, and nothing is written
    from regenopt._sweep._run import _StoreTarget, _sink, make_plan, run_block
    from regenopt._sweep._spec import sweep_spec

    spec = sweep_spec(**EDGE)
    plan, names = make_plan(spec)
    sink = _sink(tmp_path / "s.zarr", spec, plan, names)
    seen = sink.target()
    assert seen.token_file.is_file()
    k, data, front = run_block(plan, 1, _StoreTarget(seen.path, "another-run"))
    assert k == 1 and data is not None and set(names) <= set(data)
    assert not (tmp_path / "s.zarr" / ".regenopt-sweep" / "block-1").exists()
    k, data, front = run_block(plan, 1, seen)
    assert data is None and (tmp_path / "s.zarr" / ".regenopt-sweep" / "block-1").exists()
    assert len(front) == 2   # the block's non-dominated designs, one entry per condition


def test_local_cluster_workers_get_the_malloc_settings():
    """The worker processes of the sweep's own LocalCluster see WORKER_MALLOC_ENV (read by
    glibc at their start), not Dask's MALLOC_TRIM_THRESHOLD_=65536; Dask's configuration is
    left as it was."""
    import os

    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    from regenopt._sweep._run import WORKER_MALLOC_ENV, local_cluster

    before = dask.config.get("distributed.nanny.pre-spawn-environ")
    with local_cluster(1) as cluster, distributed.Client(cluster) as client:
        seen = list(client.run(lambda: {k: os.environ.get(k) for k in
                                        ("MALLOC_MMAP_THRESHOLD_",
                                         "MALLOC_TRIM_THRESHOLD_")}).values())
    assert seen == [{k: str(v) for k, v in WORKER_MALLOC_ENV.items()}]
    assert dask.config.get("distributed.nanny.pre-spawn-environ") == before
