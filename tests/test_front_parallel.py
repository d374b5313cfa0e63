"""solve_front(workers=2): the second half of the continuation path in a forked process.

The reference is the serial front of the same problem (workers=1, the existing path): the
same subproblems, warm-started differently, so the same points to IPOPT's tolerance.
"""

from __future__ import annotations

import os

import pytest

import regenopt as ro
from regenopt.optimize import get_problem, solve_front
from regenopt.optimize import pareto

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork()")

POINTS = 14


@pytest.fixture(scope="module")
def problem():
    return get_problem("zuo2013-regen")


@pytest.fixture(scope="module")
def serial(problem):
    return solve_front(problem, method="nbi", points=POINTS)


def test_two_paths_give_the_serial_front(problem, serial):
    calls = []
    front = solve_front(problem, method="nbi", points=POINTS, workers=2,
                        progress=lambda done, total, status: calls.append((done, total)))
    par = front.statistics["parallel"]
    assert par["workers"] == 2
    assert par["fork_seconds"] >= 0 and par["child_seconds"] > 0 and par["child_cpu_seconds"] > 0
    assert par["transfer_seconds"] >= 0 and par["wait_seconds"] >= 0
    assert serial.statistics["parallel"] == {"workers": 1}
    assert len(front.points) == len(serial.points) == POINTS and not front.failed
    # the points come back in the serial order (same subproblem, same label and parameters)
    for a, b in zip(serial.points, front.points):
        assert a.parameters == b.parameters
        for name in a.objectives:
            assert b.objectives[name] == pytest.approx(a.objectives[name], rel=1e-6, abs=1e-9)
    assert front.nondominated().hypervolume() == pytest.approx(
        serial.nondominated().hypervolume(), rel=1e-6)
    # every point is feasible on the numeric path (3 stroke_rms <= 0.08 m)
    for p in front.points:
        assert 3.0 * p.indices["stroke_rms_m"] <= 0.08 * (1 + 1e-6)
    # the child's solves are counted (both halves: all subproblems solved once here)
    assert front.statistics["solves"] == serial.statistics["solves"]
    assert front.statistics["numeric_checks"] == serial.statistics["numeric_checks"]
    assert [c[0] for c in calls] == list(range(1, POINTS + 1))
    assert {c[1] for c in calls} == {POINTS}


def test_without_fork_the_front_is_solved_serially(problem, serial, monkeypatch):
    monkeypatch.setattr(pareto, "_FORK_AVAILABLE", False)
    front = solve_front(problem, method="nbi", points=POINTS, workers=2)
    assert front.statistics["parallel"] == {"workers": 1,
                                            "serial_because": "no fork() on this platform"}
    assert front.design_array().tolist() == serial.design_array().tolist()


def test_an_error_in_the_child_is_raised_in_the_parent(problem, monkeypatch):
    parent = os.getpid()
    original = pareto._Driver.numeric_checks

    def check(self, sols):
        if os.getpid() != parent:
            raise ro.ModelError("raised in the worker")
        return original(self, sols)

    monkeypatch.setattr(pareto._Driver, "numeric_checks", check)
    with pytest.raises(ro.ModelError, match="raised in the worker"):
        solve_front(problem, method="nbi", points=8, workers=2)


def test_a_child_that_dies_is_a_solver_error(problem, monkeypatch):
    parent = os.getpid()
    original = pareto._Driver.numeric_checks

    def check(self, sols):
        if os.getpid() != parent:
            os._exit(3)
        return original(self, sols)

    monkeypatch.setattr(pareto._Driver, "numeric_checks", check)
    with pytest.raises(ro.SolverError, match="worker exit code 3"):
        solve_front(problem, method="nbi", points=8, workers=2)


@pytest.mark.parametrize("workers", [0, 3, True, 1.5])
def test_bad_workers(problem, workers):
    with pytest.raises(ro.ParameterError, match=f"workers must be 1 or 2; got {workers!r}"):
        solve_front(problem, points=4, workers=workers)


def test_an_error_in_the_parent_ends_the_child(problem, monkeypatch):
    import multiprocessing

    parent = os.getpid()
    original = pareto._Driver.run
    seen = []

    def run(self, **kwargs):
        if os.getpid() == parent and multiprocessing.active_children():
            seen.append(multiprocessing.active_children()[0])
            raise ro.ModelError("raised in the parent")
        return original(self, **kwargs)

    monkeypatch.setattr(pareto._Driver, "run", run)
    with pytest.raises(ro.ModelError, match="raised in the parent"):
        solve_front(problem, method="nbi", points=8, workers=2)
    assert seen and not seen[0].is_alive() and seen[0].exitcode is not None
    assert not multiprocessing.active_children()
