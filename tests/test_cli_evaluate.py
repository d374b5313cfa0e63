"""``regenopt evaluate``: JSON output, the seed's values, and one-line errors."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import pytest

from regenopt.cli import main
from regenopt.units import mph

REQUIRED = ("power_mechanical_W", "power_electrical_W", "comfort_weighted_rms_m_s2",
            "body_accel_rms_m_s2", "handling_rms", "stroke_rms_m",
            "suspension_velocity_rms_m_s", "road_intensity_q", "road_convention")


def _json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def test_seed_point_60_mph(capsys):
    res = _json(capsys, ["evaluate", "--zuo2013-gr", "64e-7", "--speed-mph", "60",
                         "--damping", "1388", "--json"])
    assert all(k in res for k in REQUIRED)
    v = mph(60)
    # seed Eq. (13): P = pi Gr V k1 per corner; Eq. (12) / Fig. 4: sqrt(pi Gr V k1 / c2)
    assert res["power_mechanical_W"] == pytest.approx(math.pi * 64e-7 * v * 182087, rel=1e-10)
    assert res["suspension_velocity_rms_m_s"] == pytest.approx(
        math.sqrt(math.pi * 64e-7 * v * 182087 / 1388), rel=1e-10)
    assert res["road_convention"] == "zuo2013"
    assert res["road_intensity_q"] == pytest.approx(2 * math.pi * 64e-7 * v, rel=1e-14)
    assert res["power_electrical_W"] is None


def test_iso8608_default_power_from_one_sided_psd(capsys):
    res = _json(capsys, ["evaluate", "--road", "C", "--speed-kmh", "100", "--json"])
    v = 100 / 3.6
    q = 2 * math.pi**2 * 256e-6 * 0.1**2 * v  # one-sided Gd -> two-sided intensity
    assert res["road_convention"] == "iso8608"
    assert res["road_intensity_q"] == pytest.approx(q, rel=1e-14)
    assert res["power_mechanical_W"] == pytest.approx(182087 * q / 2, rel=1e-9)


def test_transducer_json_and_toml(capsys, tmp_path):
    path = tmp_path / "em.toml"
    path.write_text("[transducer]\nk_e = 0.1\nk_t = 0.1\nlead = 0.01\nR = 0.5\nc_p = 150\n")
    res = _json(capsys, ["evaluate", "--transducer", str(path), "--load-resistance", "5",
                         "--gd", "256e-6", "--speed", "26.8224", "--json"])
    # L = 0: P_e = [c_eq/(c_eq + c_p)] [R_e/(R + R_e)] k1 q / 2  (DESIGN.md)
    c_eq = (2 * math.pi / 0.01) ** 2 * 0.01 / 5.5
    q = res["road_intensity_q"]
    expected = c_eq / (c_eq + 150) * 5 / 5.5 * 182087 * q / 2
    assert res["power_electrical_W"] == pytest.approx(expected, rel=1e-9)
    assert res["suspension"]["type"] == "transducer"


def test_table_output_has_units(capsys):
    assert main(["evaluate", "--road", "B", "--speed-mph", "50"]) == 0
    out = capsys.readouterr().out
    assert "mean power absorbed by the suspension" in out and " W" in out
    assert "m/s^2" in out and "ISO 8608 class B" in out


def test_readme_quick_start_table_is_what_the_command_prints(capsys):
    """The README's first printed table (the quarter car) is the command's output, and its
    labels and units are the registry's."""
    from pathlib import Path

    from regenopt.cli.evaluate import _LABELS
    from regenopt.indices import specs

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    command = re.search(r"```\npip install \. && (regenopt evaluate [^\n]*)\n```", readme).group(1)
    printed = re.search(r"The first command prints:\n\n```\n(.*?)```", readme, flags=re.S).group(1)
    assert main(command.split()[1:]) == 0
    assert capsys.readouterr().out == printed
    assert _LABELS == {s.name: s.label for s in specs("corner")}
    for s in specs("corner"):
        if f"{s.label}  " in printed:
            assert printed.split(f"{s.label}  ")[1].split("\n")[0].split()[-1] == s.unit


def _exit_code(argv):
    """Exit status of ``regenopt argv``: parser errors raise SystemExit, others return."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _bad_toml(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--road", "C", "--speed", "20", "--damping", "-5"],
         "argument --damping: must be >= 0 [N s/m]; got '-5'"),
        (["--road", "C", "--speed", "20", "--transducer", "ref-ballscrew",
          "--load-resistance", "-1"], "argument --load-resistance: must be >= 0 [Ohm]; got '-1'"),
        (["--road", "Q", "--speed", "20"], "argument --road: must be an ISO 8608 class A-H; got 'Q'"),
        (["--road", "C", "--speed", "0"], "argument --speed: must be > 0 [m/s]; got '0'"),
        (["--road", "C", "--speed-mph", "fast"], "argument --speed-mph: must be a number [mph]; got 'fast'"),
        (["--road", "C", "--speed", "20", "--damping", "nan"], "must be finite [N s/m]; got 'nan'"),
        (["--road", "C"], "one of the arguments --speed --speed-kmh --speed-mph is required"),
        (["--road", "C", "--speed", "20", "--transducer", "ref-ballscrew"],
         "--load-resistance is required with --transducer"),
        (["--road", "C", "--speed", "20", "--transducer", "nope"],
         "transducer preset 'nope' is unknown; allowed: ref-ballscrew"),
    ],
)
def test_bad_input_one_line_exit_2(capsys, argv, fragment):
    assert _exit_code(["evaluate", *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("[vehicle]\nm1 = -40.0\nm2 = 362.7\nk1 = 182087\nk2 = 20053\n",
         "m1 (wheel (unsprung) mass) must be > 0 [kg]; got -40.0"),
        ("[vehicle]\nm1 = 40.0\nm2 = 362.7\nk1 = 182087\nkk2 = 20053\n", "unknown key 'kk2'"),
        ("[vehicle]\nm1 = 40.0\nm2 = 362.7\nk1 = 182087\nk2 = 'x'\n",
         "k2 (suspension spring stiffness) must be a number [N/m]; got 'x'"),
        ("[vehicle\nm1 = 40.0\n", "is not valid TOML"),
    ],
)
def test_bad_vehicle_file_one_line_exit_2(capsys, tmp_path, text, fragment):
    path = _bad_toml(tmp_path, text)
    code = main(["evaluate", "--vehicle", path, "--road", "C", "--speed", "20", "--damping", "1000"])
    assert code == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1


def test_subprocess_no_traceback():
    # the installed entry point path: python -m regenopt, bad speed
    proc = subprocess.run([sys.executable, "-m", "regenopt", "evaluate", "--road", "C",
                           "--speed", "-1"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
    assert "--speed: must be > 0 [m/s]; got '-1'" in proc.stderr


def test_evaluate_loads_only_what_it_needs():
    """Issue 15 item 3: ``regenopt evaluate`` imports no figure, signal or optimisation library
    (matplotlib, scipy.signal, CasADi, cvxpy, plotly); scipy.linalg only for the covariance
    (``import regenopt`` alone loads no scipy: tests/test_namespace_reprs.py)."""
    heavy = ("matplotlib", "scipy.signal", "scipy.optimize", "scipy.special", "casadi",
             "cvxpy", "plotly", "regenopt.optimize")
    code = ("import sys\nfrom regenopt.cli import main\n"
            "status = main(['evaluate', '--zuo2013-gr', '64e-7', '--speed-mph', '60', "
            "'--damping', '1388'])\n"
            f"print(status, [m for m in {heavy!r} if m in sys.modules], "
            "'scipy.linalg' in sys.modules)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "98.199" in proc.stdout                      # pi Gr V k1, as test_seed_point_60_mph
    assert proc.stdout.strip().splitlines()[-1] == "0 [] True"


def test_unwritable_out_and_non_utf8_files_are_one_line(capsys, tmp_path):
    # file-system errors (an --out that is a file, a binary TOML) are one line, exit 2
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["resistance", "--transducer", "ref-ballscrew", "--road", "C", "--speed-mph",
                 "60", "--out", str(blocker)])
    err = capsys.readouterr().err
    assert code == 2 and f"--out must be a folder; {str(blocker)!r} is a file" in err
    assert err.count("\n") == 1
    binary = tmp_path / "car.toml"
    binary.write_bytes(b"\xff\xfe[vehicle]")
    code = main(["evaluate", "--vehicle", str(binary), "--road", "C", "--speed", "20"])
    err = capsys.readouterr().err
    assert code == 2 and "not UTF-8" in err and err.count("\n") == 1


@pytest.mark.parametrize("argv", [
    ["--transducer", "ref-ballscrew", "--load-resistance", "1e12"],  # very fast coil pole
    ["--road-cutoff", "1e-12"],                                      # very slow road pole
    ["--damping", "1e8"],                                            # nearly rigid damper
])
def test_stiff_but_stable_models_are_evaluated(capsys, argv):
    """The stability test is per mode (damping ratio), so widely spread stable poles pass;
    the road power k1 q / 2 holds in each case (Karnopp; cutoff 1e-12 rad/s is white)."""
    res = _json(capsys, ["evaluate", "--road", "C", "--speed-mph", "60", *argv, "--json"])
    assert res["power_mechanical_W"] == pytest.approx(182087 * res["road_intensity_q"] / 2,
                                                      rel=1e-5)


def test_extreme_road_intensity_scales_exactly(capsys):
    # the Lyapunov solve is at unit intensity, scaled by q: no overflow at Gd = 1e250 m^3
    res = _json(capsys, ["evaluate", "--gd", "1e250", "--speed", "20", "--json"])
    assert res["power_mechanical_W"] == pytest.approx(182087 * res["road_intensity_q"] / 2,
                                                      rel=1e-9)


def test_too_stiff_model_is_refused_not_wrong(capsys):
    # c = 1e12 N s/m: eigenvalues from 2e-8 to 3e10 1/s, a covariance error of order 1
    code = main(["evaluate", "--road", "C", "--speed-mph", "60", "--damping", "1e12"])
    err = capsys.readouterr().err
    assert code == 2 and "model too stiff for double precision" in err
