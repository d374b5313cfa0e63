"""The stacked-subproblem probe of ``studies.benchmarks.front_time --stacked`` (issue 15 item 2):
several subproblems of a front in one block-diagonal IPOPT call, built from the NLP's own
expressions. Measured and not taken (docs/benchmarks.md); the test keeps the probe honest:
every block solves its own subproblem."""

import json
import math
from pathlib import Path

import pytest

from studies.benchmarks import front_time


def test_stacked_blocks_solve_their_own_subproblems(tmp_path):
    out = tmp_path / "front_time"
    assert front_time.main(["--stacked", "2", "--points", "8", "--repeats", "1",
                            "--out", str(out)]) == 0
    data = json.loads(Path(f"{out}-stacked.json").read_text())
    assert data["subproblems"] == 5  # 8 points, 3 anchors
    one, two = data["rows"]
    assert (one["k"], two["k"]) == (1, 2)
    assert one["calls"] == [5] and two["calls"] == [math.ceil(5 / 2)]
    assert two["failed"] == [0]
    # the reference is the one-per-call solve of each subproblem (IPOPT tol 1e-8): a block
    # given another block's bounds (its reference point a) would end at another point
    assert one["x_diff"] == [0.0] and one["f_diff"] == [0.0]
    assert two["f_diff"][0] <= 1e-6
    assert two["x_diff"][0] <= 1e-4
    assert two["build"][0] > 0.0 and two["wall_total"][0] > two["wall"][0]


def test_stacked_rejects_a_size_below_two(capsys):
    with pytest.raises(SystemExit) as err:
        front_time.main(["--stacked", "1", "--out", "unused"])
    assert err.value.code == 2
    assert "--stacked: every K must be an integer >= 2; got [1]" in capsys.readouterr().err
