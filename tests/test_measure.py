"""Tests of regenopt.measure: the seed's §4 pipeline on signals whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from regenopt.errors import ParameterError
from regenopt.measure import parse_log, process, read_log

FS = 1000.0


def sine(amplitude, freq, duration=60.0, fs=FS, phase=0.3):
    t = np.arange(int(round(duration * fs))) / fs
    return t, amplitude * np.sin(2 * np.pi * freq * t + phase)


def test_sine_rms_values_and_power():
    """Closed form: x = A sin(w t): RMS A/sqrt2, velocity A w/sqrt2, mean power c (A w)²/2."""
    A, f, c = 0.004, 2.0, 1500.0
    _, d = sine(A, f)
    m = process(d, FS, damping=c)
    w = 2 * np.pi * f
    assert m.displacement_rms_m == pytest.approx(A / math.sqrt(2), rel=1e-6)
    # band-pass gain at 2 Hz is 1 to 1e-6; the spectral derivative is exact; what is left is
    # the end transient of the 0.1 Hz edge, -8e-6 in velocity (np.gradient: (w h)²/6 more)
    assert m.velocity_rms_m_s == pytest.approx(A * w / math.sqrt(2), rel=3e-5)
    assert m.power_mean_W == pytest.approx(c * (A * w) ** 2 / 2, rel=6e-5)
    # the peak sits in the end transient of the 0.1 Hz edge (about 1 % in velocity, see notes)
    assert m.power_peak_W == pytest.approx(c * (A * w) ** 2, rel=0.03)
    assert np.allclose(m.power, c * m.velocity**2)


def test_filter_removes_out_of_band_content_without_phase_lag():
    t, d = sine(0.004, 2.0)
    drift = 0.02 * np.sin(2 * np.pi * 0.01 * t)          # 0.01 Hz: below the band
    buzz = 1e-5 * np.sin(2 * np.pi * 300.0 * t)           # 300 Hz: above the band
    m = process(d + drift + buzz, FS, damping=1.0)
    v_true = 0.004 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t + 0.3)
    interior = slice(int(10 * FS), int(50 * FS))
    # zero phase: the filtered velocity lies on the true one sample by sample
    err = np.sqrt(np.mean((m.velocity[interior] - v_true[interior]) ** 2))
    assert err < 0.01 * np.sqrt(np.mean(v_true**2))


def test_mounting_angle_correction_and_the_seeds_numbers():
    """Seed §4.2: RMS shock velocity 0.086 m/s at 30 deg is 0.086/cos 30 = 0.099 m/s vertical,
    and c_shock = 1995 N s/m gives the mean power of one shock absorber, 14.6 W (the seed's
    value; c v² = 1995 x 0.086² = 14.75 W, so 1 %)."""
    f = 1.5
    A = 0.086 * math.sqrt(2) / (2 * np.pi * f)           # shock displacement amplitude
    _, d = sine(A, f)
    m = process(d, FS, damping=1995.0, angle_deg=30.0, damping_axis="shock")
    assert m.velocity_rms_m_s == pytest.approx(0.099, abs=5e-4)
    assert m.displacement_rms_m == pytest.approx(A / math.sqrt(2) / math.cos(math.pi / 6),
                                                 rel=1e-6)
    assert m.damping_vertical == pytest.approx(1995.0 * 0.75)
    assert m.power_mean_W == pytest.approx(14.6, rel=0.015)
    # the power does not depend on the axis the damping is given on
    vertical = process(d, FS, damping=1995.0 * 0.75, angle_deg=30.0)
    assert vertical.power_mean_W == pytest.approx(m.power_mean_W, rel=1e-12)
    # a vertical record is not corrected
    assert process(d, FS, damping=1.0, angle_deg=30.0,
                   measured_axis="vertical").displacement_rms_m == pytest.approx(
                       A / math.sqrt(2), rel=1e-6)


def test_low_sampling_rate_is_high_pass_only():
    _, d = sine(0.004, 2.0, fs=200.0)
    m = process(d, 200.0, damping=1.0)
    assert "not applied" in m.filter and "fs/2 = 100 Hz" in m.filter
    assert np.isfinite(m.velocity_rms_m_s)


# --- the derivative at low sampling rates (issue 14, item 1) -----------------------------------

#: Multi-tone logs (amplitude [m], frequency [Hz], phase [rad]): the issue's wheel hop at 11 Hz
#: with body bounce at 1.2 Hz, and three tones at phases that fall between samples, one at
#: 14.5 Hz (ω Δt = 0.91 at 100 Hz).
TONES = {
    "issue": ((0.002, 11.0, 0.0), (0.01, 1.2, 0.0)),
    "three": ((0.0015, 14.5, 1.1), (0.008, 1.3, 2.0), (0.003, 4.7, 0.4)),
}


@pytest.mark.parametrize("fs", [100.0, 200.0, 1000.0])
@pytest.mark.parametrize("tones", list(TONES))
def test_multitone_power_is_exact_at_low_sampling_rates(fs, tones):
    """Closed form: z = Σ A_k sin(ω_k t + φ_k) has mean power c Σ (A_k ω_k)² / 2 (17.206 W for
    the issue's log with c = 1388 N s/m). np.gradient (gain sin(ω Δt)/(ω Δt)) read 15.22 W at
    100 Hz (-11.5 %), 16.68 W at 200 Hz, 17.185 W at 1000 Hz (-0.12 %); the spectral derivative
    is within 1e-4 at every rate (the issue asks 0.5 %), and the 95 % batch-means interval
    contains the truth (its width comes from the end batches, which hold the error)."""
    c = 1388.0
    t = np.arange(int(round(300.0 * fs))) / fs
    z = sum(A * np.sin(2 * np.pi * f * t + ph) for A, f, ph in TONES[tones])
    true_power = c * sum((A * 2 * np.pi * f) ** 2 for A, f, _ in TONES[tones]) / 2
    if tones == "issue":
        assert true_power == pytest.approx(17.206, abs=5e-4)
    m = process(z, fs, damping=c)
    assert m.power_mean_W == pytest.approx(true_power, rel=1e-4)
    assert m.velocity_rms_m_s == pytest.approx(math.sqrt(true_power / c), rel=1e-4)
    assert abs(m.power_mean_W - true_power) <= m.power_mean_ci_W
    assert m.power_mean_ci_W < 1e-4 * true_power


def test_spectral_derivative_gain_and_exact_cases():
    """Second method: the closed-form derivative. A 14.5 Hz tone at 100 Hz (ω Δt = 0.91:
    np.gradient's RMS error 9.4 % of ω A) is differentiated to 3e-3 of ω A beyond the first and
    last 10 samples (the ends ring by the end-slope estimate's error, O((ω Δt)⁴)) and 2e-3 in
    RMS; a quadratic (which the end correction holds entirely) to rounding."""
    from regenopt.measure import spectral_derivative

    fs = 100.0
    t = np.arange(4000) / fs
    w = 2 * np.pi * 14.5
    v = spectral_derivative(np.sin(w * t + 0.7), fs)
    err = v - w * np.cos(w * t + 0.7)
    assert np.max(np.abs(err[10:-10])) < 3e-3 * w
    assert np.sqrt(np.mean(err**2)) < 2e-3 * w
    gradient_err = np.gradient(np.sin(w * t + 0.7), 1 / fs) - w * np.cos(w * t + 0.7)
    assert np.sqrt(np.mean(gradient_err**2)) > 0.09 * w
    q = 0.3 - 0.02 * t + 0.004 * t**2
    assert np.allclose(spectral_derivative(q, fs), -0.02 + 0.008 * t, rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match="at least 5 samples"):
        spectral_derivative(np.zeros(4), fs)
    with pytest.raises(ParameterError, match="fs"):
        spectral_derivative(np.zeros(10), -1.0)


@pytest.fixture(scope="module")
def quarter_car_log():
    """A quarter-car log (white road velocity: content at every frequency, 60 mph, zuo2013
    Gr = 64e-7, c = 1388 N s/m) at 1000 Hz for 120 s, and the simulator's own time average of
    the mechanical power of those samples."""
    import regenopt as ro
    from regenopt.simulate import format_log, simulate_white

    car = ro.get_vehicle("zuo2013-midsize")
    system = ro.build_model(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7),
                            ro.mph(60), weighting=None)
    sim = simulate_white(system, duration=120.0, fs=1000.0, seed=5)
    return parse_log(format_log(sim)), sim.time_average()["power_mechanical_W"]


@pytest.mark.parametrize("thin, tol", [(1, 1e-3), (5, 1e-3), (10, 2e-3)])
def test_quarter_car_stroke_thinned_to_low_rates(quarter_car_log, thin, tol):
    """The same stroke record thinned to 200 and 100 Hz measures the power of the 1000 Hz
    samples (the simulator's time average): np.gradient read -3.5 % at 200 Hz and -12.4 % at
    100 Hz. What is left at 100 Hz is the velocity above fs/2 = 50 Hz (0.1 % of its variance;
    about -0.05 % in power), which no derivative can recover; at 1000 Hz the 100 Hz low-pass."""
    log, sim_power = quarter_car_log
    m = process(log.displacement[::thin], log.fs / thin, damping=1388.0)
    assert m.power_mean_W == pytest.approx(sim_power, rel=tol)
    assert bool(m.warnings) == (thin == 10)


def test_warning_below_ten_times_the_wheel_hop():
    from regenopt.measure import LOW_FS_WARNING_HZ

    assert LOW_FS_WARNING_HZ == 150.0
    for fs, warned in ((100.0, True), (149.0, True), (150.0, False), (200.0, False)):
        _, d = sine(0.004, 2.0, duration=20.0, fs=fs)
        m = process(d, fs, damping=1.0)
        assert len(m.warnings) == int(warned)
    (line,) = process(sine(0.004, 2.0, duration=20.0, fs=100.0)[1], 100.0, damping=1.0).warnings
    assert line.startswith("fs = 100 Hz is below 150 Hz (10 x a 15 Hz wheel hop)")
    assert "fs/2 = 50 Hz" in line and "\n" not in line


def test_too_short_and_bad_parameters():
    with pytest.raises(ParameterError, match=r"too short .* 5000 samples \(5 s at 1000 Hz\); "
                                             r"need at least 10000"):
        process(np.zeros(5000), FS, damping=1.0)
    with pytest.raises(ParameterError, match="angle_deg"):
        process(np.zeros(20000), FS, damping=1.0, angle_deg=90.0)
    with pytest.raises(ParameterError, match="damping"):
        process(np.zeros(20000), FS, damping=-1.0)
    bad = np.zeros(20000)
    bad[7] = np.nan
    with pytest.raises(ParameterError, match="sample 7 is not finite"):
        process(bad, FS, damping=1.0)


# --- log files ----------------------------------------------------------------------------------

def write(tmp_path, text, name="log.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_read_log_units_and_comments(tmp_path):
    rows = "\n".join(f"{k / 100:.2f},{k},{2 * k}" for k in range(5))
    p = write(tmp_path, f"# made by hand\ntime_s,shock_mm,other\n{rows}\n")
    log = read_log(p)
    assert log.fs == pytest.approx(100.0)
    assert log.axis == "shock" and log.column == "shock_mm"
    assert np.allclose(log.displacement, np.arange(5) * 1e-3)
    assert log.comments == ("made by hand",)
    no_time = write(tmp_path, "stroke_m\n0.1\n0.2\n", "b.csv")
    assert read_log(no_time, fs=50.0).fs == 50.0


@pytest.mark.parametrize("text, fs, message", [
    ("time_s,height_m\n0,1\n", None, r"no displacement column in the header \(line 1\)"),
    ("time_s,stroke_m\n0,0.1\n0.01,abc\n", None,
     r"line 3, column 'stroke_m': 'abc' is not a finite number"),
    ("# c\ntime_s,stroke_m\n0,0.1\n0.01\n", None, r"line 4: 1 cells, the header has 2"),
    ("time_s,stroke_m\n0,0\n0.01,0\n0.02,0\n0.05,0\n0.06,0\n", None,
     r"non-uniform sampling at line 5: time step 0.03 s, the log's step is 0.01 s"),
    ("time_s,stroke_m\n0,0\n0.01,0\n0.02,0\n", 50.0, r"--fs 50 Hz disagrees .* \(100 Hz\)"),
    ("stroke_m\n0\n0\n", None, r"no time_s column: give the sampling frequency"),
    ("time_s,stroke_m,shock_m\n0,0,0\n", None, r"several displacement columns"),
    ("# only comments\n", None, r"no header line"),
    ("time_s,stroke_m\n0,nan\n", None, r"line 2, column 'stroke_m': 'nan'"),
])
def test_bad_logs_name_the_problem_and_the_line(tmp_path, text, fs, message):
    p = write(tmp_path, text)
    with pytest.raises(ParameterError, match=message):
        read_log(p, fs=fs)


def test_missing_named_column(tmp_path):
    p = write(tmp_path, "time_s,stroke_m\n0,0\n")
    with pytest.raises(ParameterError, match=r"no column 'shock_m' in the header \(line 1\)"):
        read_log(p, column="shock_m")
    with pytest.raises(ParameterError, match="cannot read log"):
        read_log(tmp_path / "absent.csv")
    assert parse_log("time_s,stroke_m\n0,1\n0.5,2\n").fs == pytest.approx(2.0)


def test_zero_phase_filter_equals_sosfiltfilt_with_the_same_padding():
    """Second method: scipy's sosfiltfilt (steady-state initial conditions) on the same even
    extension; they differ only by the start-up state, which decays inside the 30 s pad."""
    import scipy.signal

    from regenopt.measure import _zero_phase

    x = np.random.default_rng(0).standard_normal(100_000)
    sos = scipy.signal.butter(4, [0.1, 100.0], btype="bandpass", fs=FS, output="sos")
    ours = _zero_phase(sos, x, 30_000)
    ref = scipy.signal.sosfiltfilt(sos, x, padtype="even", padlen=30_000)
    assert np.max(np.abs(ours - ref)) < 1e-3 * np.std(ref)
    assert np.max(np.abs(ours - ref)[20_000:-20_000]) < 1e-5 * np.std(ref)


# --- logs with one column per corner (the half car) -------------------------------------------

def test_corner_logs_are_read_in_one_pass_with_their_units(tmp_path):
    from regenopt.measure import parse_corner_logs, read_corner_logs

    rows = "\n".join(f"{k / 100:.2f},{k},{2 * k},{3 * k}" for k in range(5))
    p = write(tmp_path, f"# half car\ntime_s,front.stroke_mm,rear.shock_m,other_m\n{rows}\n")
    logs = read_corner_logs(p)
    assert list(logs) == ["front", "rear"]
    assert logs["front"].axis == "vertical" and logs["rear"].axis == "shock"
    assert np.allclose(logs["front"].displacement, np.arange(5) * 1e-3)
    assert np.allclose(logs["rear"].displacement, 2.0 * np.arange(5))
    assert logs["front"].fs == logs["rear"].fs == pytest.approx(100.0)
    assert logs["rear"].comments == ("half car",)
    # the single-column reader finds the per-corner columns but wants one chosen
    with pytest.raises(ParameterError, match=r"per-corner displacement columns "
                                             r"\(front.stroke_mm, rear.shock_m\)"):
        read_log(p)
    assert np.array_equal(read_log(p, column="rear.shock_m").displacement,
                          logs["rear"].displacement)
    # a quarter-car log is the single entry "" of the same reader
    quarter = parse_corner_logs("time_s,stroke_m\n0,1\n0.5,2\n")
    assert list(quarter) == [""] and quarter[""].column == "stroke_m"
    with pytest.raises(ParameterError, match="several displacement columns for corner 'front'"):
        parse_corner_logs("time_s,front.stroke_m,front.shock_m\n0,1,1\n")
    with pytest.raises(ParameterError, match=r"line 3, column 'rear.stroke_m': 'x'"):
        parse_corner_logs("time_s,front.stroke_m,rear.stroke_m\n0,1,1\n0.1,1,x\n")


def test_combined_power_of_corners():
    """The total is the sum of the corners' means; its interval is that of the summed trace:
    for two identical corners (perfectly correlated) exactly twice one corner's, for
    independent noise about √2 times (not 2: the interval is not the sum of the intervals)."""
    from regenopt.measure import combined_power

    rng = np.random.default_rng(1)
    d = np.cumsum(rng.standard_normal(120_000)) * 1e-5
    m = process(d, FS, damping=1000.0)
    total, half = combined_power([m, m])
    assert total == pytest.approx(2 * m.power_mean_W, rel=1e-12)
    assert half == pytest.approx(2 * m.power_mean_ci_W, rel=1e-12)
    other = process(np.cumsum(rng.standard_normal(120_000)) * 1e-5, FS, damping=1000.0)
    total, half = combined_power([m, other])
    assert total == pytest.approx(m.power_mean_W + other.power_mean_W, rel=1e-12)
    assert half < 0.9 * (m.power_mean_ci_W + other.power_mean_ci_W)
    short = process(d[:60_000], FS, damping=1000.0)
    with pytest.raises(ParameterError, match="same fs and length"):
        combined_power([m, short])


def test_psd_integrates_to_the_variance_and_peaks_at_the_tones(tmp_path):
    """Parseval: ∫ PSD df = variance of each processed signal; a two-tone log peaks at its
    tones; the figure has the two panels and the trace legends sit above the axes."""
    from regenopt.io import save_figure
    from regenopt.measure import displacement_velocity_psd, plot_displacement, plot_psd

    fs, T = 200.0, 300.0
    t = np.arange(int(T * fs)) / fs
    z = 0.002 * np.sin(2 * np.pi * 11 * t) + 0.01 * np.sin(2 * np.pi * 1.2 * t)
    m = process(z, fs, damping=1388.0)
    f, p_d, p_v = displacement_velocity_psd(m)
    df = f[1] - f[0]
    assert np.sum(p_d) * df == pytest.approx(np.var(m.displacement), rel=2e-2)
    assert np.sum(p_v) * df == pytest.approx(np.var(m.velocity), rel=2e-2)
    # the displacement PSD peaks at 1.2 Hz (larger amplitude), the velocity PSD at 11 Hz
    # (velocity amplitudes 0.0754 vs 0.138 m/s)
    assert f[np.argmax(p_d)] == pytest.approx(1.2, abs=2 * df)
    assert f[np.argmax(p_v)] == pytest.approx(11.0, abs=2 * df)
    fig = plot_psd(m)
    assert len(fig.axes) == 2 and fig.axes[1].get_xscale() == "log"
    assert save_figure(fig, tmp_path / "psd.png").stat().st_size > 0
    trace = plot_displacement(m)
    ax = trace.axes[0]
    trace.draw_without_rendering()   # runs the constrained layout
    legend_box = ax.get_legend().get_window_extent()
    assert legend_box.y0 >= ax.get_window_extent().y1 - 1   # above the data area
