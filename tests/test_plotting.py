"""Tests of regenopt.plotting: the helpers draw what they are given, in the units they say.

Reference values: unit factors from regenopt.units (1 mph = 0.44704 m/s exactly, 1 km/h = 1/3.6
m/s); the magnitude of a complex gain 3 + 4j is 5.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from regenopt import plotting as rp  # noqa: E402
from regenopt.errors import ParameterError  # noqa: E402


def test_speed_in_units() -> None:
    assert rp.speed_in([0.44704, 26.8224], "mph") == pytest.approx([1.0, 60.0], rel=1e-12)
    assert rp.speed_in(10.0, "km/h") == pytest.approx(36.0, rel=1e-12)
    with pytest.raises(ParameterError, match="speed unit must be one of m/s, km/h, mph; got 'kn'"):
        rp.speed_in(1.0, "kn")


def test_speed_sweep_figure_styles_and_secondary_axis() -> None:
    v = np.array([50.0, 100.0]) * 0.44704  # 50 and 100 mph [m/s]
    fig, ax = rp.speed_sweep_figure(v, [rp.Series([1.0, 2.0], "B", "good"),
                                        rp.Series([2.0, 4.0], "C", "average", color="r")],
                                    quantity=("power", "W"), note="convention x")
    try:
        good, avg = ax.lines
        assert good.get_linestyle() == "--" and avg.get_linestyle() == "-"
        assert list(good.get_xdata()) == pytest.approx([50.0, 100.0])
        assert ax.get_xlim() == pytest.approx((0.0, 100.0))
        assert ax.get_ylabel() == "power [W]"
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["B", "C"]
        top = ax.child_axes[0] if ax.child_axes else None
        assert top is not None and top.get_xlabel() == "speed [m/s]"
        fig.canvas.draw()  # the top axis maps 0-100 mph to 0-44.704 m/s
        assert top.get_xlim() == pytest.approx((0.0, 44.704), rel=1e-12)
    finally:
        plt.close(fig)


def test_sensitivity_and_frequency_figures() -> None:
    fig, ax = rp.sensitivity_figure([0.5, 1.0, 2.0], [rp.Series([0.7, 1.0, 1.4], "comfort")],
                                    parameter="damping c2")
    try:
        assert ax.get_xlabel() == "damping c2 / nominal [-]"
        assert len(ax.lines) == 3  # two reference lines + the curve
    finally:
        plt.close(fig)
    fig, ax = rp.frequency_response_figure([1.0, 10.0], [rp.Series(np.array([3 + 4j, 1j]), "H")],
                                           quantity=("|H|", "-"))
    try:
        assert list(ax.lines[0].get_ydata()) == pytest.approx([5.0, 1.0])
        assert ax.get_xscale() == "log" and ax.get_xlabel() == "frequency [Hz]"
    finally:
        plt.close(fig)


def test_shade_claim_adds_a_labelled_box() -> None:
    fig, ax = rp.new_figure()
    try:
        patch = rp.shade_claim(ax, (30, 70), (0.1, 0.15), "seed")
        assert patch.get_x() == 30 and patch.get_width() == 40
        assert patch.get_height() == pytest.approx(0.05) and patch.get_label() == "seed"
    finally:
        plt.close(fig)
