"""The numeric cross-checks of a front, all points at once (issue 15 item 2).

Reference: :meth:`DesignProblem.evaluate_design`, i.e. :func:`regenopt.h2.evaluate` per
design (scipy's Bartels-Stewart on the full model, a second method against the batch's
block elimination). The batch's graph is cached by :func:`regenopt.batch.cached_evaluator`;
its loaded copy must evaluate exactly as a freshly built :class:`BatchEvaluator`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import regenopt as ro
from regenopt import batch as batch_module
from regenopt.batch import BatchEvaluator, cached_evaluator
from regenopt.optimize import DesignProblem, Objective, Variable, get_problem, solve_front
from regenopt.optimize import nlp as nlp_module
from regenopt.optimize.nlp import RawSolution

CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")


def _random_designs(problem: DesignProblem, count: int, seed: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    return [{v.name: float(v.from_unit(x)) for v, x in zip(problem.variables, row)}
            for row in rng.random((count, len(problem.variables)))]


def _viscous_problem() -> DesignProblem:
    return DesignProblem(
        vehicle=CAR, suspension=ro.ViscousDamper(c=1500.0), road=ROAD, speed=20.0,
        variables=(Variable(name="c", lower=300.0, upper=5000.0),
                   Variable(name="k2", lower=10e3, upper=40e3)),
        objectives=(Objective(index="comfort_weighted_rms_m_s2"),
                    Objective(index="handling_rms")))


@pytest.mark.parametrize("make", [lambda: get_problem("zuo2013-regen"), _viscous_problem],
                         ids=["transducer", "viscous"])
def test_evaluate_designs_equals_evaluate_design(make):
    problem = make()
    designs = _random_designs(problem, 60, seed=15)
    got = problem.evaluate_designs(designs)
    assert problem.batch_evaluator() is not None  # the batch path ran
    for design, values in zip(designs, got):
        ref = problem.evaluate_design(design)
        assert list(values) == list(ref)  # same keys, same order, None where not applicable
        for k, v in ref.items():
            if v is None:
                assert values[k] is None, k
            elif k == "liftoff_probability":
                # the batch computes 1 - erf (no erfc in CasADi): about 1e-16 absolute
                assert values[k] == pytest.approx(v, rel=1e-10, abs=1e-16), k
            else:
                assert values[k] == pytest.approx(v, rel=1e-10), k


def test_designs_the_batch_does_not_settle_go_through_evaluate_design(monkeypatch):
    problem = get_problem("zuo2013-regen")
    designs = _random_designs(problem, 6, seed=3)
    real = problem.batch_evaluator()

    class Unsettled:
        """The real batch, with design 2 reported unstable and design 4 too stiff."""
        varying, index_names = real.varying, real.index_names

        def __call__(self, arrays):
            res = real(arrays)
            stable, stiff = res.stable.copy(), res.too_stiff.copy()
            stable[2], stiff[4] = False, True
            return type(res)(**{**res.__dict__, "stable": stable, "too_stiff": stiff})

    original = DesignProblem.evaluate_design
    seen = []

    def reference(self, design):
        seen.append(design)
        if design is designs[4]:
            raise ro.ModelError("refused by the reference path")
        return original(self, design)

    monkeypatch.setattr(DesignProblem, "evaluate_design", reference)
    got = problem.evaluate_designs(designs, batch=Unsettled())
    assert seen == [designs[2], designs[4]]
    assert got[2] == original(problem, designs[2])  # the reference's own numbers
    assert isinstance(got[4], ro.ModelError) and "refused" in str(got[4])
    assert got[0]["stroke_rms_m"] == pytest.approx(
        original(problem, designs[0])["stroke_rms_m"], rel=1e-10)


def test_few_designs_are_evaluated_one_by_one(monkeypatch):
    problem = get_problem("zuo2013-regen")
    designs = _random_designs(problem, problem.BATCH_MIN_DESIGNS - 1, seed=4)

    def no_batch(*args, **kwargs):
        raise AssertionError("no batch for so few designs")

    monkeypatch.setattr(DesignProblem, "batch_evaluator", no_batch)
    assert problem.evaluate_designs(designs) == [problem.evaluate_design(d) for d in designs]
    more = _random_designs(problem, 2 * problem.BATCH_MIN_DESIGNS, seed=5)  # batch=False
    assert problem.evaluate_designs(more, batch=False) == [problem.evaluate_design(d)
                                                           for d in more]


def test_cached_evaluator_loads_what_was_built(tmp_path, monkeypatch):
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    problem = get_problem("zuo2013-regen")
    args = (problem.structure(), problem.base_values(), ("R_e", "M", "k2"))
    built = cached_evaluator(*args)
    assert built.metadata["graph"].startswith("built, cached in")
    assert cached_evaluator(*args) is built  # kept in this process
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    fresh = BatchEvaluator(*args, backend="replay")

    def from_casadi(self, function):
        raise AssertionError("a cached replay read its instructions from CasADi again")

    with monkeypatch.context() as m:   # the replay programs come from the cache entry
        m.setattr(batch_module._Replay, "__init__", from_casadi)
        loaded = cached_evaluator(*args)
    assert loaded is not built and loaded.metadata["graph"].startswith("cached ")
    assert loaded.metadata["path"] == fresh.metadata["path"] == "replay"
    for name in ("_model", "_fast", "_indices"):
        assert getattr(loaded, name).program == getattr(fresh, name).program, name
    rng = np.random.default_rng(7)
    arrays = {"R_e": 10 ** rng.uniform(-1, 2, 300), "M": rng.uniform(300, 1300, 300),
              "k2": rng.uniform(10e3, 40e3, 300)}
    a, b = loaded(arrays), fresh(arrays)
    for k in fresh.index_names:
        assert np.array_equal(a.indices[k], b.indices[k]), k  # the same graph, bit for bit
    assert np.array_equal(a.stable, b.stable)


def test_cached_evaluator_rebuilds_a_broken_entry_and_works_without_a_cache(tmp_path,
                                                                              monkeypatch):
    problem = get_problem("zuo2013-regen")
    args = (problem.structure(), problem.base_values(), ("R_e", "M", "k2"))
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    cached_evaluator(*args)
    (entry,) = tmp_path.glob("graph-*.pickle")
    entry.write_bytes(b"not a pickle")
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    again = cached_evaluator(*args)
    assert again.metadata["graph"].startswith("built, cached in")
    assert entry.read_bytes() != b"not a pickle"
    blocked = tmp_path / "file"
    blocked.write_text("a file, not a directory")
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(blocked))
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    plain = cached_evaluator(*args)
    assert plain.metadata["graph"].startswith("built (not cached:")
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob("file/*"))
    one = plain({"R_e": np.array([5.0]), "M": np.array([600.0]), "k2": np.array([2e4])})
    assert one.stable.all()
    with pytest.raises(ro.ParameterError, match="backend must be 'replay' or 'compiled'"):
        cached_evaluator(*args, backend="auto")


def _two_objectives() -> DesignProblem:
    return DesignProblem(
        name="small", vehicle=CAR, suspension=ro.get_transducer("ref-ballscrew"), road=ROAD,
        speed=ro.mph(60), weighting="zuo-nayfeh",
        variables=(Variable(name="R_e", lower=0.5, upper=20.0, log=True),
                   Variable(name="lead", lower=0.005, upper=0.02)),
        objectives=(Objective(index="comfort_weighted_rms_m_s2", reference=3.0),
                    Objective(index="power_electrical_W", sense="max", reference=0.0)))


def test_a_corrupted_point_is_caught_by_the_batched_check(monkeypatch):
    # IPOPT "succeeds" with covariance entries 1 % off the design's exact covariance: the
    # NLP's indices then disagree with the numeric path. Subproblem A is corrupted on its
    # first attempt only (retried from the next start, then accepted); subproblem B on
    # every attempt (reported as failed with the check's status).
    problem = _two_objectives()
    original = nlp_module.ScalarisedNLP.solve
    calls: dict[float, int] = {}
    subproblems: list[float] = []

    def corrupting(self, **kwargs):
        sol = original(self, **kwargs)
        if not np.any(np.asarray(kwargs["utopia"]) != 0.0):
            return sol  # the anchors
        key = float(np.asarray(kwargs["objective_upper"])[0])
        if key not in calls:
            subproblems.append(key)
        calls[key] = calls.get(key, 0) + 1
        first = key == subproblems[0] and calls[key] == 1
        if first or (len(subproblems) > 1 and key == subproblems[1]):
            x = sol.x.copy()
            x[self.n_variables + 1 + self.n_epigraph:] *= 1.01
            return RawSolution(x=x, lam_x=sol.lam_x, lam_g=sol.lam_g, status=sol.status,
                               success=True, iterations=sol.iterations,
                               model_evaluations=sol.model_evaluations,
                               points_evaluated=sol.points_evaluated,
                               parameters=sol.parameters, fixed=sol.fixed)
        return sol

    batched = []
    real_batch = DesignProblem.evaluate_designs

    def spy(self, designs, **kwargs):
        batched.append(len(designs))
        return real_batch(self, designs, **kwargs)

    monkeypatch.setattr(nlp_module.ScalarisedNLP, "solve", corrupting)
    monkeypatch.setattr(DesignProblem, "evaluate_designs", spy)
    front = solve_front(problem, method="nbi", points=7)
    assert max(batched) == 5  # the five subproblems checked in one batch
    assert len(front.failed) == 1
    bad = front.failed[0]
    assert bad.status == "model_disagreement" and bad.attempts == 4
    assert bad.statuses == ["model_disagreement"] * 4
    retried = [p for p in front.points if p.parameters.get("reference_point_scaled", [None])[0]
               == subproblems[0]]
    assert len(retried) == 1 and retried[0].attempts == 2
    assert len(front.points) == 6
    for p in front.points:
        assert p.model_agreement <= 1e-6
        ref = problem.evaluate_design(p.design)
        for k, v in p.objectives.items():
            assert v == pytest.approx(ref[k], rel=1e-10)


def test_front_time_benchmark_runs_and_writes_its_results(tmp_path):
    import json
    from pathlib import Path

    import pandas as pd

    from studies.benchmarks import front_time

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "front_time"
    assert front_time.main(["--trees", str(root), "--points", "5", "--workers", "1",
                            "--rounds", "1", "--repeats", "1", "--out", str(out)]) == 0
    table = pd.read_csv(f"{out}.csv")
    assert table["points"].tolist() == [5] and table["ratio_median"].tolist() == [1.0]
    data = json.loads(Path(f"{out}.json").read_text())
    (row,) = data["rows"]
    # the split is measured inside the front: build + solves + checks within its wall time
    assert row["build"][0] + row["solver"][0] + row["checks"][0] <= row["wall"][0]
    assert row["hypervolume"] > 0


def test_cached_evaluator_keys_on_values_and_code(tmp_path, monkeypatch):
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    problem = get_problem("zuo2013-regen")
    structure, values = problem.structure(), problem.base_values()
    heavier = {**values, "m2": values["m2"] * 1.5}  # another body mass: another graph
    a = cached_evaluator(structure, values, ("R_e", "M", "k2"))
    b = cached_evaluator(structure, heavier, ("R_e", "M", "k2"))
    assert len(list(tmp_path.glob("graph-*.pickle"))) == 2
    one = {"R_e": np.array([5.0]), "M": np.array([600.0]), "k2": np.array([2e4])}
    design = {"R_e": 5.0, "lead": 2.0 * np.pi / 600.0, "k2": 2e4}
    ref = ro.evaluate(dataclasses.replace(problem.vehicle_for(design), m2=CAR.m2 * 1.5),
                      problem.suspension_for(design), ROAD, problem.speed,
                      weighting=problem.weighting)
    assert b(one).indices["comfort_weighted_rms_m_s2"][0] == pytest.approx(
        ref.comfort_weighted_rms_m_s2, rel=1e-10)
    assert a(one).indices["comfort_weighted_rms_m_s2"][0] != pytest.approx(
        ref.comfort_weighted_rms_m_s2, rel=1e-3)
    # other code (a changed core module): not the stored graph
    monkeypatch.setattr(batch_module, "_EVALUATORS", {})
    monkeypatch.setattr(batch_module, "_code_digest", lambda: b"other code")
    c = cached_evaluator(structure, values, ("R_e", "M", "k2"))
    assert c.metadata["graph"].startswith("built, cached in")
    assert len(list(tmp_path.glob("graph-*.pickle"))) == 3
