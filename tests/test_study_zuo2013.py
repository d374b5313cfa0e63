"""Smoke and validation tests of the Zuo & Zhang (2013) study (regenopt.studies.zuo2013).

Reference values and where they come from:

* the seed's statements (section 3.1): RMS suspension velocity 0.1-0.15 m/s (B) and 0.2-0.3 m/s
  (C) at 30-70 mph, 100-400 W at 60 mph for four wheels. The seed states them at a resolution of
  0.05 m/s and 100 W, so each computed end, rounded to that resolution, must equal the stated
  bound;
* Eq. 13, P = π Gr V k1: exact under the seed's convention, so 1e-9 relative (linear algebra);
* optimal damping 0.4 c2 (comfort) and 1.6 c2 (handling), read off the seed's Fig. 12. Its
  damping axis resolves 0.2 c2 (both values are multiples of 0.2), so the band is half a step,
  ±0.1 c2, and the minimum over a 0.2-step grid must be exactly 0.4 and 1.6;
* the convention factor q_iso / q_zuo for classes B and C at their geometric means:
  2π²·64e-6·0.1² / (2π·16e-7) = 0.4 π, by hand;
* misprints: the corrected closed forms of regenopt.analytic agree with the Lyapunov values
  to 1e-9; the printed ones do not (by more than 10 %); the seed's Eq. 10 integral over
  0..inf, by quadrature of the frequency response, is 1/2 of the Lyapunov mean square (1e-8,
  quadrature tolerance 1e-11).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import regenopt.io
from regenopt.cli import main as cli_main
from regenopt.errors import ParameterError
from regenopt.studies import zuo2013 as z

from .figure_data import capture_figures, line_starting

ROOT = Path(__file__).resolve().parents[1]


def _run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli_main(argv)
        except SystemExit as exc:  # argparse errors
            code = int(exc.code)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """One run of `regenopt reproduce zuo2013` on a coarse grid (3 speeds, 3 ratios)."""
    out = tmp_path_factory.mktemp("zuo2013")
    with pytest.MonkeyPatch.context() as mp:
        figures = capture_figures(mp, regenopt.io)      # the study saves through regenopt.io
        code, stdout, stderr = _run_cli(["reproduce", "zuo2013", "--out", str(out),
                                         "--points", "3"])
    summary = json.loads((out / "summary.json").read_text()) if code == 0 else {}
    return {"out": out, "code": code, "stdout": stdout, "stderr": stderr, "summary": summary,
            "figures": figures}


@pytest.mark.slow
def test_cli_writes_every_figure_and_reports(cli_run: dict) -> None:
    assert cli_run["code"] == 0, cli_run["stderr"]
    out: Path = cli_run["out"]
    for stem in z.FIGURES:
        path = out / f"{stem}.png"
        assert path.is_file(), stem
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
    for name in ("summary.json", "validation.md", "speed_sweep_zuo2013.csv",
                 "speed_sweep_iso8608.csv", "sensitivity.csv"):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob(".*.tmp")) and not list(out.glob(".*.png"))
    # progress on stderr, one line per figure; where it wrote on stdout
    assert cli_run["stderr"].count("reproduce zuo2013: [") == len(z.FIGURES)
    assert f"wrote {len(z.FIGURES)} figures" in cli_run["stdout"]
    assert str(out) in cli_run["stdout"]


def _columns(path: Path) -> dict[str, np.ndarray]:
    """A numeric CSV table by column."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _sensitivity_rows(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """sensitivity.csv by parameter, then by column."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        table = out.setdefault(r["parameter"], {})
        for k, v in r.items():
            if k != "parameter":
                table.setdefault(k, []).append(float(v))
    return {p: {k: np.array(v) for k, v in t.items()} for p, t in out.items()}


SEED_GR = {"good": 16e-7, "average": 64e-7}                  # seed section 3 (quoted in data)
ISO_GD = {"good": 64e-6, "average": 256e-6}                   # ISO 8608 B and C (tests/data)
SEED_K1, SEED_C2, SEED_M1, SEED_M2, SEED_K2 = 182087.0, 1388.0, 40.0, 362.7, 20053.0


@pytest.mark.slow
def test_figures_show_the_seeds_closed_forms_and_the_result_tables(cli_run: dict) -> None:
    """Read back the data of every figure: the power and velocity curves against the seed's
    closed forms (Eq. 12, Eq. 13; Karnopp k1 q/2 with the ISO 8608 q for the other
    convention), Fig. 11 against Eq. 11, the power sensitivities against Eq. 13 (∝ k1,
    independent of m1, m2, c2, k2), and the other curves against the CSV tables written
    beside them."""
    assert cli_run["code"] == 0, cli_run["stderr"]
    figs, out = cli_run["figures"], cli_run["out"]
    assert sorted(figs) == sorted(f"{stem}.png" for stem in z.FIGURES)
    zuo = {"good": "good road (B)", "average": "average road (C)"}
    iso = {"good": "good road, ISO 8608 class B", "average": "average road, ISO 8608 class C"}

    def ax_of(stem):
        return figs[f"{stem}.png"].axes[0]

    for stem in ("fig04_suspension_velocity", "fig04_suspension_velocity_conventions"):
        for road, gr in SEED_GR.items():
            mph, y = line_starting(ax_of(stem), zuo[road])
            v = 0.44704 * mph
            np.testing.assert_allclose(y, np.sqrt(math.pi * gr * v * SEED_K1 / SEED_C2),
                                       rtol=1e-9, err_msg=stem)          # Eq. 12
    for stem, wheels in (("fig05_power_four_wheels", 4), ("fig05_power_four_wheels_conventions", 4),
                         ("fig18_power_one_absorber", 1),
                         ("fig18_power_one_absorber_conventions", 1)):
        for road, gr in SEED_GR.items():
            mph, y = line_starting(ax_of(stem), zuo[road])
            np.testing.assert_allclose(y, wheels * math.pi * gr * 0.44704 * mph * SEED_K1,
                                       rtol=1e-9, err_msg=stem)          # Eq. 13
            if stem.endswith("_conventions"):                  # Karnopp with q of ISO 8608
                mph, y = line_starting(ax_of(stem), iso[road])
                q = 2 * math.pi**2 * ISO_GD[road] * 0.1**2 * 0.44704 * mph
                np.testing.assert_allclose(y, wheels * SEED_K1 * q / 2, rtol=1e-9)
    x, y = line_starting(ax_of("fig05_power_four_wheels"), "seed §3.1")
    assert list(zip(x, y)) == [(60, 100), (60, 400)]           # "100-400 W ... at 60 mph"
    x, y = line_starting(ax_of("fig18_power_one_absorber"), "seed road test")
    assert (x[0], y[0]) == (25, 14.6)
    x, y = line_starting(ax_of("fig18_power_one_absorber"), "road test × 2.2")
    assert (x[0], y[0]) == (25, pytest.approx(14.6 * 2.2, rel=1e-12))
    # Fig. 11: |(x2' - x1')/x0'| of seed Eq. 11, nominal and heavy body
    ax = ax_of("fig11_frequency_response")
    for prefix, m2 in (("nominal", SEED_M2), ("perturbed", z.FIG11_BODY_MASS_RATIO * SEED_M2)):
        f, y = line_starting(ax, prefix)
        w = 2 * np.pi * f
        h = SEED_K1 * m2 * w**2 / (((SEED_K1 - SEED_M1 * w**2) * (SEED_K2 - m2 * w**2)
                                     - m2 * SEED_K2 * w**2)
                                    + 1j * w * SEED_C2 * (SEED_K1 - SEED_M1 * w**2 - m2 * w**2))
        np.testing.assert_allclose(y, np.abs(h), rtol=1e-9, err_msg=prefix)
    # the other speed curves: the tables written beside them
    tables = {c: _columns(out / f"speed_sweep_{c}.csv") for c in ("zuo2013", "iso8608")}
    for stem, column, scale in (("fig03_suspension_displacement", "stroke_rms_m", 1e3),
                                ("fig06_ride_comfort", "comfort_weighted_rms_m_s2", 1.0),
                                ("fig07_road_handling", "handling_rms", 1.0)):
        for road in SEED_GR:
            for fig_stem, convention, label in ((stem, "zuo2013", zuo[road]),
                                                (f"{stem}_conventions", "zuo2013", zuo[road]),
                                                (f"{stem}_conventions", "iso8608", iso[road])):
                mph, y = line_starting(ax_of(fig_stem), label)
                t = tables[convention]
                np.testing.assert_allclose(mph, t["speed_mph"], rtol=1e-12)
                np.testing.assert_allclose(y, scale * t[f"{road}_{column}"], rtol=1e-12,
                                           err_msg=(fig_stem, label))
    for road in SEED_GR:
        _, y = line_starting(ax_of("fig06_ride_comfort"), f"{road} road, exact ISO 2631-1 Wk")
        np.testing.assert_allclose(y, tables["zuo2013"][f"{road}_comfort_iso2631_rms_m_s2"],
                                   rtol=1e-12)
    # sensitivities: power from Eq. 13, comfort and handling from sensitivity.csv
    sens = _sensitivity_rows(out / "sensitivity.csv")
    for stem, parameter in (("fig08_tyre_stiffness", "k1"), ("fig09_wheel_mass", "m1"),
                            ("fig10_body_mass", "m2"), ("fig12_damping", "c2"),
                            ("fig13_spring_stiffness", "k2")):
        ax = ax_of(stem)
        ratio, power = line_starting(ax, "mean power absorbed")
        np.testing.assert_allclose(power, ratio if parameter == "k1" else 1.0, rtol=1e-9,
                                   err_msg=stem)
        table = sens[parameter]
        np.testing.assert_allclose(ratio, table["ratio"], rtol=1e-12)
        for prefix, column in (("ride comfort", "comfort_weighted_rms_m_s2_normalised"),
                               ("road handling", "handling_rms_normalised")):
            _, y = line_starting(ax, prefix)
            np.testing.assert_allclose(y, table[column], rtol=1e-12, err_msg=(stem, prefix))


@pytest.mark.slow
def test_summary_provenance(cli_run: dict) -> None:
    s = cli_run["summary"]
    prov = s["provenance"]
    assert prov["regenopt_version"]
    assert prov["convention"] == "zuo2013" and s["figures_convention"] == "zuo2013"
    assert prov["q_formula"]["zuo2013"].startswith("q = 2 pi Gr V")
    assert prov["roads"]["zuo2013"]["good"]["coefficient"] == 16e-7
    assert prov["roads"]["iso8608"]["average"]["coefficient"] == 256e-6
    assert prov["vehicle"]["k1"] == 182087.0 and prov["damper"]["c"] == 1388.0
    assert len(prov["speed_grid_mph"]) == 3
    assert sorted(s["figures"]) == sorted(f"{stem}.png" for stem in z.FIGURES)


@pytest.mark.slow
def test_summary_headline_against_seed(cli_run: dict) -> None:
    h = cli_run["summary"]["headline"]["zuo2013"]
    # seed §3.1: 100-400 W at 60 mph (four wheels, B..C), stated at a 100 W resolution
    p_good = h["good"]["60_mph"]["power_four_wheels_W"]
    p_avg = h["average"]["60_mph"]["power_four_wheels_W"]
    assert round(p_good, -2) == 100 and round(p_avg, -2) == 400
    # Eq. 13, P = pi Gr V k1 per corner (exact)
    v60 = 60 * 0.44704
    for road, gr in (("good", 16e-7), ("average", 64e-7)):
        p = h[road]["60_mph"]["power_one_corner_W"]
        assert p == pytest.approx(math.pi * gr * v60 * 182087.0, rel=1e-9)
        q = h[road]["60_mph"]["q_m2_s"]
        assert q == pytest.approx(2 * math.pi * gr * v60, rel=1e-12)
    # seed §3.1: 0.1-0.15 (B) and 0.2-0.3 m/s (C) at 30-70 mph, 0.05 m/s resolution
    for road, (lo, hi) in (("good", (0.10, 0.15)), ("average", (0.20, 0.30))):
        v30 = h[road]["30_mph"]["suspension_velocity_rms_m_s"]
        v70 = h[road]["70_mph"]["suspension_velocity_rms_m_s"]
        assert round(v30 / 0.05) * 0.05 == pytest.approx(lo)
        assert round(v70 / 0.05) * 0.05 == pytest.approx(hi)
    # the factor between conventions, by hand: 0.4 pi for both classes
    f = cli_run["summary"]["convention_factor_q_iso_over_q_zuo"]
    assert f["good"] == pytest.approx(0.4 * math.pi, rel=1e-12)
    assert f["average"] == pytest.approx(0.4 * math.pi, rel=1e-12)
    hi = cli_run["summary"]["headline"]["iso8608"]
    assert hi["good"]["60_mph"]["power_four_wheels_W"] == pytest.approx(0.4 * math.pi * p_good,
                                                                        rel=1e-9)


def test_validation_numbers_against_seed() -> None:
    n = z.validation()["numbers"]
    assert n["eq13_max_rel_dev"] < 1e-9
    assert n["power_k1_linearity_max_rel_dev"] < 1e-9
    for parameter, dev in n["power_insensitivity_max_rel_dev"].items():
        assert dev < 1e-9, parameter
    o = n["optimal_damping_ratio"]
    # seed Fig. 12: 0.4 c2 and 1.6 c2, read at a 0.2 c2 resolution -> band of half a step
    assert abs(o["comfort_zuo_nayfeh"] - 0.4) <= 0.1
    assert abs(o["comfort_iso2631"] - 0.4) <= 0.1
    assert abs(o["handling"] - 1.6) <= 0.1
    assert o["comfort_zuo_nayfeh_on_seed_grid"] == pytest.approx(0.4)
    assert o["handling_on_seed_grid"] == pytest.approx(1.6)
    # second method for the handling optimum: the closed form (brent tolerance 1e-9 in log c)
    assert o["handling"] == pytest.approx(o["handling_closed_form"], rel=1e-6)
    # Fig. 11: heavier body -> lower body-mode frequency and damping ratio, same RMS velocity
    (f0, z0), (f1, z1) = n["fig11"]["nominal_mode_Hz_zeta"], n["fig11"]["heavy_mode_Hz_zeta"]
    assert f1 < f0 and z1 < z0
    assert n["fig11"]["rms_velocity_rel_change"] < 1e-9
    _check_road_test(n["super_compact"])


def _seed_quote_number(pattern: str) -> float:
    """A number of the seed's road test, parsed from its quoted sentence (tests/data)."""
    lines = (ROOT / "tests" / "data" / "preset_sources.txt").read_text(encoding="utf-8")
    match = re.search(pattern, "\n".join(x for x in lines.splitlines() if x.startswith("seed: ")))
    assert match, pattern
    return float(match.group(1).replace(",", ""))


def _check_road_test(sc: dict) -> None:
    """Section 4 against the seed's printed numbers (quoted in tests/data/preset_sources.txt,
    verbatim in the seed: tests/test_params.py) and the mid-size theory against Eq. 13."""
    one = _seed_quote_number(r"RMS power of one shock absorber is ([\d.]+) W")
    total = _seed_quote_number(r"vehicle will be ([\d.]+) W at 25 mph")
    scaling = _seed_quote_number(r"should be \$([\d.]+)~")
    v_abs = _seed_quote_number(r"velocity profile is only ([\d.]+) m/s")
    angle = _seed_quote_number(r"at an angle about ([\d.]+) deg")
    v_vert = _seed_quote_number(r"= ([\d.]+)\$ m/sec")
    # the study's table of section 4 is the seed's
    t = z.ROAD_TEST
    assert (t["power_one_absorber_W"], t["power_four_wheels_W"], t["scaling"]) == (one, total,
                                                                                  scaling)
    assert (t["rms_velocity_absorber_m_s"], t["absorber_angle_deg"],
            t["rms_velocity_vertical_m_s"]) == (v_abs, angle, v_vert)
    # the seed prints the four-absorber total to 1 W (58 W; Conclusion 1: "60 W"), the
    # vertical velocity to 1 mm/s and the scaling 1.48^2 to one decimal
    assert round(sc["four_wheels_W"]) == total
    assert round(sc["vertical_velocity_m_s"], 3) == v_vert
    assert round(sc["mass_ratio"], 2) == 1.48 and round(sc["mass_ratio_squared"], 1) == scaling
    assert sc["curb_weights_from_lb_kg"] == pytest.approx((1088.0, 1610.8), abs=0.5)
    # mid-size theory at 25 mph, one absorber: Eq. 13, P = pi Gr V k1, Gr of the seed's B and C
    v25 = 25 * 0.44704                               # mph -> m/s (exact definition)
    for road, gr in (("good", 16e-7), ("average", 64e-7)):
        eq13 = math.pi * gr * v25 * 182087.0
        assert sc["theory_one_absorber_W"][road] == pytest.approx(eq13, rel=1e-9), road
    # §4.3 / Fig. 18: the road test x 2.2 lies between the theory on B and C
    assert math.pi * 16e-7 * v25 * 182087.0 < one * scaling < math.pi * 64e-7 * v25 * 182087.0
    assert sc["scaled_one_absorber_W"] == pytest.approx(one * scaling, rel=1e-12)


def test_misprint_evidence() -> None:
    m = z.validation()["numbers"]["misprints"]
    assert m["eq6"]["q_literal_over_q_eq6"] == pytest.approx(math.pi, rel=1e-12)
    assert m["table1"]["factor_used_over_table"] == pytest.approx(4 * math.pi**2 / 10, rel=1e-12)
    assert m["table1"]["iso_class_of_equivalent"] == {"good": "B", "average": "C"}
    for key in ("body_accel_rms_m_s2", "handling_rms"):
        a = m["appendix"][key]
        assert a["corrected_closed_form"] == pytest.approx(a["lyapunov"], rel=1e-9), key
        assert abs(a["printed"] / a["lyapunov"] - 1) > 0.1, key
    acc, eta = m["appendix"]["body_accel_rms_m_s2"], m["appendix"]["handling_rms"]
    # dimensional check: the same inputs in g-mm-s give the same acceleration (consistent
    # formula) but another dimensionless tyre-load ratio (inconsistent formula)
    assert acc["printed_in_g_mm_s"] == pytest.approx(acc["printed"], rel=1e-12)
    assert abs(eta["printed_in_g_mm_s"] / eta["printed"] - 1) > 1.0
    # Eq. 10 printed over 0..inf: half the H2 norm (quadrature vs Lyapunov, error bound ~1e-11)
    assert m["eq10"]["one_sided_over_lyapunov"] == pytest.approx(0.5, rel=1e-8)
    for eq, diff in m["transfer_functions_max_rel_diff"].items():
        assert diff < 1e-9, eq
    assert m["eq2"]["max_rel_diff_transducer_vs_damper"] < 1e-12
    assert m["eq2"]["rel_diff_velocity_ke_kt"] < 1e-12
    assert m["eq2"]["rel_diff_velocity_ke2"] > 0.05


def test_docs_validation_tables_are_the_generated_ones() -> None:
    doc = (ROOT / "docs" / "validation.md").read_text(encoding="utf-8")
    assert z.validation_markdown(z.validation()) in doc


def test_sensitivity_is_independent_of_road_and_speed() -> None:
    ratios = [0.5, 2.0]
    a = z.sensitivity("k2", ratios, road=z.study_roads("zuo2013")["good"], speed=5.0)
    b = z.sensitivity("k2", ratios, road=z.study_roads("iso8608")["average"], speed=30.0)
    for key in a.normalised:
        assert a.normalised[key] == pytest.approx(b.normalised[key], rel=1e-9), key


def test_bad_points_is_one_line_exit_2(tmp_path: Path) -> None:
    code, stdout, stderr = _run_cli(["reproduce", "zuo2013", "--out", str(tmp_path),
                                     "--points", "1"])
    assert code == 2 and stdout == ""
    assert len(stderr.strip().splitlines()) == 1
    assert "--points" in stderr and "'1'" in stderr


def test_out_is_a_file_is_one_line_exit_2(tmp_path: Path) -> None:
    target = tmp_path / "taken"
    target.write_text("x")
    code, _, stderr = _run_cli(["reproduce", "zuo2013", "--out", str(target)])
    assert code == 2
    assert stderr.strip().splitlines() == [
        f"regenopt reproduce: error: --out must be a folder; {str(target)!r} is a file"]


def test_unknown_study_and_thin_entry_point(tmp_path: Path) -> None:
    code, _, stderr = _run_cli(["reproduce", "nosuchpaper", "--out", str(tmp_path)])
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and "nosuchpaper" in stderr
    from studies.zuo2013 import main

    target = tmp_path / "file"
    target.write_text("x")
    with contextlib.redirect_stderr(io.StringIO()) as err:
        assert main(["--out", str(target)]) == 2
    assert "is a file" in err.getvalue()


def test_run_study_rejects_bad_options(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="format must be png, svg or pdf; got 'jpg'"):
        z.run_study(tmp_path, fmt="jpg", progress=None)
    with pytest.raises(ParameterError, match="convention must be one of"):
        z.run_study(tmp_path, convention="iso", progress=None)
    with pytest.raises(ParameterError, match="points .* must be an integer >= 2; got 1"):
        z.run_study(tmp_path, points=1, progress=None)
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
def test_iso8608_convention_svg(tmp_path: Path) -> None:
    """The other convention and format: every figure written, headline per convention."""
    result = z.run_study(tmp_path, fmt="svg", convention="iso8608", points=2, progress=None)
    assert [p.name for p in result.figures] == [f"{stem}.svg" for stem in z.FIGURES]
    for path in result.figures:
        assert path.read_text(encoding="utf-8").lstrip().startswith("<?xml"), path.name
    summary = json.loads(result.summary.read_text())
    assert summary["provenance"]["convention"] == "iso8608"
    assert result.headline["q_formula"].startswith("q = 2 pi^2 Gd(n0)")


def test_study_does_not_import_the_cli() -> None:
    """The library never imports the CLI: the study and its entry point load without it."""
    import subprocess

    code = ("import sys, regenopt.studies.zuo2013, studies.zuo2013; "
            "bad = sorted(m for m in sys.modules if m.startswith('regenopt.cli')); "
            "print(bad); sys.exit(1 if bad else 0)")
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(root)})
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_entry_point_bad_option_is_one_line(capsys: pytest.CaptureFixture) -> None:
    from studies.zuo2013 import main

    with pytest.raises(SystemExit) as exc:
        main(["--out", "x", "--points", "1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["python -m studies.zuo2013: error: argument --points: must be an integer "
                   ">= 2; got '1'"]


def test_fig3_shows_the_stroke_in_mm() -> None:
    """Issue 14 item 9: the suspension stroke axis is in mm (the data are the SI values x 1e3)."""
    sweep = z.speed_sweep("zuo2013", [10.0, 26.8224])
    fig = z._speed_figure("fig03_suspension_displacement", sweep, {})
    ax = fig.axes[0]
    assert ax.get_ylabel().endswith("[mm]")
    y = ax.get_lines()[1].get_ydata()   # the average road: 12.51 mm at 60 mph (README table)
    assert y[-1] == pytest.approx(1e3 * sweep.values["average"]["stroke_rms_m"][-1], rel=1e-12)
    assert 12.0 < y[-1] < 13.0
