"""Smoke test of ``python -m studies.conventions`` (the numbers of docs/theory.md)."""

from __future__ import annotations

import math
import re

from studies.conventions import main


def test_conventions_study_prints_the_documented_factors(capsys):
    assert main(["--speed-mph", "60"]) == 0
    out = capsys.readouterr().out
    ratios = [float(x) for x in re.findall(r"ratio = ([0-9.]+) \(pi", out)]
    assert ratios and all(abs(r - math.pi) < 1e-6 for r in ratios)       # Eq. 6 vs its PSD
    assert "(ratio 3.9478)" in out                                        # 0.4 pi^2, Table 1
    assert "q x 1.2566" in out                                            # 0.4 pi, ISO means
    assert "392.8 W four wheels" in out and "493.6 W four wheels" in out
    assert "largest deviation 2.52 % at 158.5 Hz" in out and "in 0.2-63 Hz 0.82 %" in out
    assert "A: < 32" in out and "C: 128-512" in out
