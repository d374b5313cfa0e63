"""The front-figures benchmark (studies/benchmarks/front_figures.py): its report from
measured times and its argument checks (the timed runs are the benchmark's, not a test's)."""

from __future__ import annotations

import pytest

from studies.benchmarks import front_figures


def _result():
    draw = lambda a, b: {"times": {"front_3d": a, "all 8 PNG figures, one call": b},  # noqa: E731
                         "sizes": {"front_3d": 110_400}, "groups": [["front_3d"], []],
                         "html": True}
    return {"rounds": 2, "repeats": 2, "points": 100, "loads": [0.5, 0.7, 0.9],
            "draws": {"this checkout": [draw([0.08, 0.10], [0.6, 0.7]), draw([0.09, 0.12],
                                                                            [0.65, 0.8])],
                      "baseline": [draw([0.10, 0.2], [0.9, 1.0]), draw([0.11, 0.3], [0.8, 1.1])]},
            "command": {"this checkout": {"wall": [1.4, 1.5, 1.7], "cpu": [2.0, 2.1, 2.2]},
                        "baseline": {"wall": [1.6, 1.8, 2.0], "cpu": [2.4, 2.5, 2.6]}},
            "command_rounds": 3}


def test_report_pools_the_repeats_of_every_process_and_gives_the_ratio():
    text = front_figures.report(_result(), ["--baseline", "/tmp/base"])
    assert text.startswith(f"## {front_figures.SECTION}\n")
    rows = {line.split(" | ")[0]: line for line in text.splitlines() if line.startswith("| ")}
    # 3-D: this 0.08, 0.09, 0.10, 0.12 (median 0.095), baseline 0.10, 0.11, 0.2, 0.3 (0.155)
    assert rows["| `front_3d`"] == ("| `front_3d` | 0.080 / 0.095 | 0.100 / 0.155 | 1.25x, "
                                    "1.63x | 110 / 110 |")
    assert "| all 8 PNG figures, one call | 0.600 / 0.675 | 0.800 / 0.950 | 1.33x, 1.41x |" in text
    assert "| this checkout | 1.40 / 1.50 / 1.70 | 2.00 / 2.10 / 2.20 |" in text
    assert "baseline / this checkout: 1.20x (wall)" in text          # 1.8 / 1.5
    assert "load average (1 min) 0.5 to 0.9" in text


@pytest.mark.parametrize("argv, message", [
    (["--rounds", "0"], "--rounds must be at least 1; got 0"),
    (["--command-rounds", "-1"], "--command-rounds must be 0 or more; got -1"),
    (["--baseline", "/nonexistent-checkout"], "--baseline must be a checkout with a regenopt/"),
])
def test_bad_arguments_exit_2_with_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        front_figures.main([*argv, "--out", "/nonexistent/benchmarks.md"])
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
