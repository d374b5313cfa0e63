"""regenopt.sweep / ``regenopt sweep``: values against regenopt.evaluate, identical stores
(serial, LocalCluster, resumed, a killed worker), robust indices, the non-dominated subset,
and one-line errors for bad sweep files."""

from __future__ import annotations

import socket
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import regenopt as ro
from regenopt.cli import main

xr = pytest.importorskip("xarray")

BASE = """
[sweep]
vehicle = "zuo2013-midsize"
transducer = "ref-ballscrew"
roads = ["B", "C"]
speeds_mph = [30, 60]
chunk_size = 6
[sweep.axes.R_e]
start = 0.5
stop = 50.0
num = 12
scale = "log"
[sweep.axes.lead]
values = [0.005, 0.01, 0.02]
[[sweep.limits]]
index = "stroke_rms_m"
factor = 3.0
upper = 0.02
[[sweep.objectives]]
index = "comfort_weighted_rms_m_s2"
[[sweep.objectives]]
index = "power_electrical_W"
"""

CAR = ro.get_vehicle("zuo2013-midsize")
TR = ro.get_transducer("ref-ballscrew")


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def same_bits(a, b) -> None:
    """Every variable and coordinate of two datasets equal bit for bit (NaN == NaN)."""
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        x, y = np.asarray(a[name].values), np.asarray(b[name].values)
        assert x.shape == y.shape, name
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), name
        else:
            assert x.tolist() == y.tolist(), name
    assert a.attrs == b.attrs


def reference(R_e: float, lead: float, road: str, speed: float) -> dict:
    tr = TR.with_load(R_e)
    tr = ro.Transducer.from_lead(lead=lead, k_e=tr.k_e, k_t=tr.k_t, R=tr.R, R_e=R_e, L=tr.L,
                                 J=tr.J, c_p=tr.c_p, c_0=tr.c_0)
    return ro.evaluate(CAR, tr, ro.Road.iso8608_class(road), speed).indices()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    spec = write(tmp, BASE)
    return spec, ro.sweep(spec, tmp / "serial.zarr", workers=0).load()


def test_sweep_equals_evaluate(serial):
    _, ds = serial
    assert ds["power_electrical_W"].dims == ("R_e", "lead", "road", "speed")
    assert list(ds.road.values) == ["B", "C"]
    assert ds.speed.values == pytest.approx([ro.mph(30), ro.mph(60)], rel=1e-15)
    assert ds.speed.attrs["units"] == "m/s" and ds.R_e.attrs["units"] == "Ohm"
    assert ds["power_electrical_W"].attrs["units"] == "W"
    assert ds.attrs["road_convention"] == "iso8608" and "regenopt_version" in ds.attrs
    rng = np.random.default_rng(3)
    for _ in range(6):
        i, j, r, s = (int(rng.integers(n)) for n in (12, 3, 2, 2))
        cell = ds.isel(R_e=i, lead=j, road=r, speed=s)
        ref = reference(float(cell.R_e), float(cell.lead), str(cell.road.values),
                        float(cell.speed))
        for name, value in ref.items():
            got = float(cell[name])
            # the batch path's lift-off probability is 1 - erf(...): 1e-16 absolute
            # (regenopt.batch module notes); every other index to 1e-10 relative
            tol = 1e-15 if name == "liftoff_probability" else 1e-300
            assert got == pytest.approx(value, rel=1e-10, abs=tol), name
        # feasibility against the limit, from the reference value
        assert bool(cell.feasible) == (3 * ref["stroke_rms_m"] <= 0.02)


def test_pareto_is_the_filter_of_regenopt_optimize(serial):
    from regenopt.optimize import nondominated_mask

    _, ds = serial
    total = 0
    for r in range(2):
        for s in range(2):
            cell = ds.isel(road=r, speed=s)
            ok = (cell.feasible & cell.stable).values.ravel()
            P = np.column_stack([cell.comfort_weighted_rms_m_s2.values.ravel()[ok],
                                 -cell.power_electrical_W.values.ravel()[ok]])
            expected = np.zeros(ok.size, dtype=bool)
            expected[np.flatnonzero(ok)[nondominated_mask(P)]] = True
            assert np.array_equal(cell.pareto.values.ravel(), expected)
            total += expected.sum()
    assert total >= 6


def test_prefilters_keep_exactly_the_nondominated_rows(monkeypatch):
    # m = 2: one sort (_nondominated_2d); m = 3: the sieve of pivots
    import regenopt._sweep._run

    from regenopt._sweep import nondominated
    from regenopt.optimize import nondominated_mask

    monkeypatch.setattr(regenopt._sweep._run, "_SIEVE", 128)   # sieve rounds on few rows
    rng = np.random.default_rng(0)
    for m in (2, 3):
        P = rng.random((1500, m))
        P[:50] = P[50:100]                       # duplicates are all kept
        P[:, 0] = np.round(P[:, 0], 2)           # ties in one objective
        expected = np.flatnonzero(nondominated_mask(P))
        assert np.array_equal(np.sort(nondominated(P)), expected)


def test_local_cluster_and_resume_give_identical_stores(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    spec, ref = serial
    # LocalCluster with 2 workers (threads: processes take seconds to start here)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        same_bits(ro.sweep(spec, tmp_path / "cluster.zarr", client=client).load(), ref)

    class Stop(Exception):
        pass

    def interrupt(done, total, text):
        if done == 3:
            raise Stop

    out = tmp_path / "resumed.zarr"
    with pytest.raises(Stop):
        ro.sweep(spec, out, workers=0, progress=interrupt)
    assert len(list((out / ".regenopt-sweep").iterdir())) == 3
    seen = []
    resumed = ro.sweep(spec, out, workers=0, progress=lambda d, t, x: seen.append(d),
                       log=seen.append)
    assert "resuming: 3 of 6 chunks" in seen[0] and seen[1:] == [4, 5, 6]
    same_bits(resumed.load(), ref)
    # NetCDF (resumed from its parts folder) holds the same numbers
    nc = tmp_path / "r.nc"
    with pytest.raises(Stop):
        ro.sweep(spec, nc, workers=0, progress=interrupt)
    assert not nc.exists() and len(list((tmp_path / "r.nc.parts").glob("block-*"))) == 3
    got = ro.sweep(spec, nc, workers=0).load()
    for name in ref.data_vars:
        assert np.array_equal(got[name].values, ref[name].values, equal_nan=True), name


def test_a_lost_worker_mid_sweep_leaves_a_complete_result(serial, tmp_path):
    # A LocalCluster in this process; the worker threads (processes=False: worker processes
    # take ~15 s to start on this loaded 2-core machine). One worker is closed while it holds
    # tasks (running or finished and not yet fetched); the scheduler gives them to the other one.
    distributed = pytest.importorskip("distributed")
    spec, ref = serial
    lost = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:

        def close_one(done, total, text):
            if not lost:
                worker = next(iter(cluster.workers.values()))
                state = cluster.scheduler.workers[worker.address]
                held = len([t for t in [*state.processing, *state.has_what]
                            if str(t.key).startswith("run_block")])
                cluster.sync(worker.close, executor_wait=False)
                lost.append(held)

        got = ro.sweep(spec, tmp_path / "lost.zarr", client=client, progress=close_one).load()
        assert len(client.nthreads()) == 1
    assert lost and lost[0] > 0   # the closed worker had chunks, running or done, not fetched
    same_bits(got, ref)


def test_robust_indices_against_evaluate(tmp_path):
    text = """
[sweep]
transducer = "ref-ballscrew"
roads = ["C"]
speeds_m_s = [20.0]
[sweep.axes.R_e]
values = [2.0, 8.0]
[sweep.uncertain]
samples = 6
seed = 4
quantile = 0.75
[sweep.uncertain.k1]
distribution = "uniform"
relative = 0.1
[sweep.uncertain.m2]
distribution = "normal"
relative_std = 0.05
[[sweep.limits]]
index = "stroke_rms_m_worst"
upper = 0.01
"""
    ds = ro.sweep(write(tmp_path, text), workers=0)
    k1 = ds.uncertain_k1.values
    m2 = ds.uncertain_m2.values
    assert ((k1 >= 0.9 * CAR.k1) & (k1 <= 1.1 * CAR.k1)).all() and k1.std() > 0
    road = ro.Road.iso8608_class("C")
    for R_e in (2.0, 8.0):
        vals = {}
        for a, b in zip(k1, m2):
            car = ro.QuarterCar(m1=CAR.m1, m2=float(b), k1=float(a), k2=CAR.k2)
            for k, v in ro.evaluate(car, TR.with_load(R_e), road, 20.0).indices().items():
                vals.setdefault(k, []).append(v)
        cell = ds.sel(R_e=R_e).isel(road=0, speed=0)
        for name in ("power_electrical_W", "comfort_weighted_rms_m_s2", "stroke_rms_m"):
            x = np.array(vals[name])
            worst = x.min() if name == "power_electrical_W" else x.max()
            for stat, want in (("mean", x.mean()), ("std", x.std(ddof=1)),
                               ("q75", np.quantile(x, 0.75)), ("worst", worst)):
                assert float(cell[f"{name}_{stat}"]) == pytest.approx(want, rel=1e-10), stat
        nominal = ro.evaluate(CAR, TR.with_load(R_e), road, 20.0)
        assert float(cell.power_electrical_W) == pytest.approx(nominal.power_electrical_W,
                                                               rel=1e-10)
        assert bool(cell.feasible) == (max(vals["stroke_rms_m"]) <= 0.01)
    # the same seed gives the same draws; another seed others
    again = ro.sweep(write(tmp_path, text), workers=0)
    assert np.array_equal(again.uncertain_k1.values, k1)


def test_samples_are_seeded_scipy_qmc(tmp_path):
    from scipy.stats import qmc

    text = """
[sweep]
transducer = "ref-ballscrew"
roads = ["C"]
speeds_mph = [60]
[sweep.axes.lead]
values = [0.01, 0.02]
[sweep.sample]
method = "sobol"
n = 16
seed = 7
[sweep.sample.axes.R_e]
lower = 1.0
upper = 100.0
scale = "log"
[sweep.sample.axes.k2]
lower = 10e3
upper = 40e3
"""
    ds = ro.sweep(write(tmp_path, text), workers=0)
    assert ds["power_electrical_W"].dims == ("lead", "design", "road", "speed")
    u = qmc.Sobol(2, rng=np.random.default_rng(7)).random_base2(4)
    assert np.allclose(ds.R_e.values, 10 ** (2 * u[:, 0]), rtol=1e-13)
    assert np.allclose(ds.k2.values, 10e3 + 30e3 * u[:, 1], rtol=1e-13)
    j = 5
    cell = ds.isel(design=j, lead=1, road=0, speed=0)
    car = ro.QuarterCar(m1=CAR.m1, m2=CAR.m2, k1=CAR.k1, k2=float(ds.k2[j]))
    tr = ro.Transducer.from_lead(lead=0.02, k_e=TR.k_e, k_t=TR.k_t, R=TR.R,
                                 R_e=float(ds.R_e[j]), L=TR.L, J=TR.J, c_p=TR.c_p)
    ref = ro.evaluate(car, tr, ro.Road.iso8608_class("C"), ro.mph(60))
    assert float(cell.handling_rms) == pytest.approx(ref.handling_rms, rel=1e-10)
    lhs = ro.sweep(write(tmp_path, text.replace('"sobol"', '"lhs"')), workers=0)
    v = np.sort(np.log10(lhs.R_e.values))       # one point per stratum of 16
    assert (np.floor(v / (2 / 16)) == np.arange(16)).all()


def test_without_distributed_the_chunks_run_in_process(monkeypatch, tmp_path, serial):
    spec, ref = serial
    monkeypatch.setitem(sys.modules, "distributed", None)     # import distributed fails
    notes = []
    got = ro.sweep(spec, workers=2, log=notes.append)
    assert any("regenopt[distributed]" in n and "in this process" in n for n in notes)
    for name in ref.data_vars:
        assert np.array_equal(got[name].values, ref[name].values), name


def test_parquet_is_a_flat_table(serial, tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    spec, ref = serial
    assert main(["sweep", str(spec), "--out", str(tmp_path / "t.parquet"), "--workers", "0",
                 "--quiet"]) == 0
    frame = pd.read_parquet(tmp_path / "t.parquet")
    assert len(frame) == ref["stable"].size
    assert {"R_e", "lead", "road", "speed", "power_electrical_W", "pareto"} <= set(frame)
    row = frame[(frame.road == "C") & (frame.lead == 0.01)].iloc[3]
    want = ref.sel(road="C", lead=0.01, R_e=row.R_e, speed=row.speed)
    assert row.power_electrical_W == float(want.power_electrical_W)


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize("edit, expected", [
    (("[sweep.axes.lead]", "[sweep.axes.leed]"), "unknown axis 'leed'; allowed: m1, m2"),
    (("num = 12", "num = 0"), "axis 'R_e' num must be an integer >= 1; got 0"),
    (("start = 0.5", "start = 50.0"), "empty range: start 50.0 must be < stop 50.0"),
    (("values = [0.005, 0.01, 0.02]", "values = []"), "axis 'lead': empty range"),
    (("chunk_size = 6", "chunk_size = 0"), "chunk_size must be an integer >= 1; got 0"),
])
def test_bad_sweep_files_one_line_exit_2(tmp_path, capsys, edit, expected):
    spec = write(tmp_path, BASE.replace(*edit))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o.zarr"), "--workers", "0",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err
    assert not (tmp_path / "o.zarr").exists()


def test_unreachable_scheduler_and_foreign_out(tmp_path, capsys):
    pytest.importorskip("distributed")
    spec = write(tmp_path, BASE)
    address = f"tcp://127.0.0.1:{_closed_port()}"
    t0 = time.perf_counter()
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o.zarr"), "--scheduler",
                 address, "--quiet"]) == 2
    assert time.perf_counter() - t0 < 10
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and address in err and "within 10 s" in err, err
    assert not (tmp_path / "o.zarr").exists()
    foreign = tmp_path / "data.zarr"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("not a sweep")
    assert main(["sweep", str(spec), "--out", str(foreign), "--workers", "0", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"regenopt sweep: error: --out {str(foreign)!r} exists and is not a regenopt "
                   "sweep store; choose another path or remove it")
    assert (foreign / "keep.txt").read_text() == "not a sweep"


def test_half_car_and_a_mix_file(tmp_path):
    # a half car (flat names as in evaluate --json) on the conditions of a mix file
    mix = Path(__file__).resolve().parents[1] / "docs" / "formats" / "mix-grid.toml"
    text = f"""
[sweep]
vehicle = "zuo2013-half-car"
transducer = "ref-ballscrew"
mix = "{mix}"
[sweep.axes."front.R_e"]
values = [3.0, 6.0]
[sweep.axes."rear.R_e"]
values = [4.0]
"""
    ds = ro.sweep(write(tmp_path, text), workers=0)
    assert ds["front.handling_rms"].dims == ("front.R_e", "rear.R_e", "condition")
    from regenopt.resistance import load_mix

    conditions = load_mix(mix).conditions
    assert list(ds.condition.values) == [c.label for c in conditions]
    car = ro.get_vehicle("zuo2013-half-car")
    c = conditions[5]
    ref = ro.evaluate(car, {"front": TR.with_load(6.0), "rear": TR.with_load(4.0)}, c.road,
                      c.speed).flat()
    cell = ds.isel({"front.R_e": 1, "rear.R_e": 0, "condition": 5})
    assert float(cell.speed) == c.speed and float(cell.weight) == c.weight
    # indices without a value on this vehicle (the corners' comfort: at the CG and points)
    assert not {k for k, v in ref.items() if v is None} & set(ds.data_vars)
    assert {k for k, v in ref.items() if v is not None} <= set(ds.data_vars)
    for name, value in ((k, v) for k, v in ref.items() if v is not None):
        tol = 1e-15 if name.endswith("liftoff_probability") else 1e-300
        assert float(cell[name]) == pytest.approx(value, rel=1e-10, abs=tol), name
