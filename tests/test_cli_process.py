"""The command's own process: Ctrl-C gives exit status 130 and no --out, wherever it lands.

A terminal sends SIGINT to the whole foreground process group (the command and its figure
processes). Compiled code may catch the KeyboardInterrupt: CasADi turns one raised inside
its callbacks into a failed evaluation, which IPOPT survives; numpy's import turns one into
an ImportError; an extension returning with it pending gives a SystemError. The command
records the signal itself (``regenopt.cli.raise_if_interrupted``) and classifies those
errors (``regenopt.errors.caused_by_interrupt``). And the process runs one BLAS thread unless told
otherwise (``regenopt.cli.BLAS_THREADS``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from regenopt.cli import main
from regenopt.errors import RegenoptError, caused_by_interrupt

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    paths = [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}


def test_the_command_line_is_in_its_own_code_before_numpy_loads():
    """``import regenopt`` and ``import regenopt.cli`` load no numpy: a Ctrl-C during the
    imports of a command (numpy, scipy, CasADi: 0.2-0.4 s) reaches ``main``'s handler."""
    code = "import sys, regenopt, regenopt.cli; print('numpy' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=_env(), timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "False", done.stderr


def _raised(kind: type[BaseException], message: str = "", cause: BaseException | None = None
            ) -> BaseException:
    try:
        raise kind(message) from cause
    except BaseException as exc:   # noqa: BLE001 (the object is what the test needs)
        return exc


@pytest.mark.parametrize("exc, interrupted", [
    (_raised(ImportError, "Error importing numpy", KeyboardInterrupt()), True),
    (_raised(SystemError, "<function DM.__array__> returned a result with an exception set",
             KeyboardInterrupt()), True),
    (_raised(RuntimeError, "Error in Function::call for 'regenopt_front' [IpoptInterface] "
                           "at .../casadi/core/function.cpp:514:\nKeyboardInterrupt"), True),
    (_raised(RuntimeError, "Error in Function::call: .../function.cpp: Invalid argument"), False),
    (_raised(ImportError, "No module named 'plotly'"), False),
    (_raised(SystemError, "bad argument", ValueError("x")), False),
])
def test_errors_of_compiled_code_are_recognised_as_interrupts(exc, interrupted):
    # the texts are those CasADi 3.7 and numpy 2 print (seen on this machine with SIGINT
    # sent at random times during `regenopt pareto`)
    assert caused_by_interrupt(exc) is interrupted


def test_an_interrupt_that_compiled_code_swallowed_still_ends_with_130(tmp_path, capsys,
                                                                       monkeypatch):
    """The solve catches the KeyboardInterrupt of a SIGINT (as CasADi's callbacks do) and
    returns a front: the command still exits 130 and writes no --out."""
    import regenopt.cli.pareto as pareto

    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT is not at Python's default handler in this test process")
    real = pareto.solve_front

    def swallowing(*args, **kwargs):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)           # the handler runs here and raises
        except KeyboardInterrupt:
            pass                      # what CasADi does with it inside IPOPT's callbacks
        return real(*args, **kwargs)

    monkeypatch.setattr(pareto, "solve_front", swallowing)
    out = tmp_path / "front"
    code = main(["pareto", "--preset", "zuo2013-regen", "--points", "4", "--no-figures",
                 "--out", str(out), "--quiet"])
    assert code == 130
    assert capsys.readouterr().err.strip().splitlines() == ["regenopt pareto: interrupted"]
    assert list(tmp_path.iterdir()) == []
    # and the handler is Python's own again (main also runs in-process, as here)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    # the next command is not taken for interrupted
    monkeypatch.setattr(pareto, "solve_front", real)
    assert main(["pareto", "--preset", "zuo2013-regen", "--points", "4", "--no-figures",
                 "--out", str(out), "--quiet"]) == 0


@pytest.mark.skipif(not hasattr(os, "fork"), reason="figure processes need fork")
def test_the_figure_process_leaves_ctrl_c_to_the_command(tmp_path):
    """SIGINT to the figure process (a terminal sends it to the whole group) does not end
    it; a figure process that is gone anyway is one RegenoptError when the front is sent."""
    from regenopt.cli._figures import FigureWorkers
    from regenopt.optimize import get_problem, solve_front

    front = solve_front(get_problem("zuo2013-regen"), points=3)
    with FigureWorkers(1) as workers:
        process = workers._call._process
        time.sleep(1.0)               # the process is past its first line by now
        os.kill(process.pid, signal.SIGINT)
        time.sleep(0.5)
        assert process.is_alive()
    with FigureWorkers(1) as workers:
        workers._call._process.kill()
        workers._call._process.join()
        with pytest.raises(RegenoptError, match="figure process ended before the front"):
            workers.start(front.nondominated(), tmp_path)


def test_casadis_own_line_on_the_interrupt_is_left_out_of_stderr():
    """After a Ctrl-C, CasADi's report of the KeyboardInterrupt it caught (written through
    sys.stderr in these pieces, as CasADi 3.8 writes it, captured on this machine) is left
    out; other text, other CasADi lines and an unfinished line pass unchanged."""
    import io

    from regenopt.cli import _WithoutCasadiInterruptLine

    pieces = ["CasADi - ", "2026", "-", "12", "-", "15", " ", "13", ":", "23", ":", "23",
              ' WARNING("', "KeyboardInterruptException", '") [',
              ".../casadi/interfaces/ipopt/ipopt_nlp.cpp:132", "]\n"]
    out = io.StringIO()
    err = _WithoutCasadiInterruptLine(out)
    err.write("regenopt pareto: 3/100 subproblems\n")
    for piece in pieces:
        err.write(piece)
    err.write("CasADi - 2026-12-15 13:23:24 WARNING(\"other\") [x.cpp:1]\nnext\n")
    err.write("regenopt pareto: interrupted\n")
    err.write("CasADi - unfinished")
    err.close_line()
    assert out.getvalue() == ("regenopt pareto: 3/100 subproblems\n"
                              "CasADi - 2026-12-15 13:23:24 WARNING(\"other\") [x.cpp:1]\n"
                              "next\nregenopt pareto: interrupted\nCasADi - unfinished")


def test_ctrl_c_to_the_process_group_while_solving(tmp_path):
    """As a terminal does it: SIGINT to the command and its figure processes once the front
    is being solved: exit 130, one line 'interrupted' at the end, no --out, no process left."""
    out = tmp_path / "front"
    proc = subprocess.Popen([sys.executable, "-m", "regenopt", "pareto", "--preset",
                             "zuo2013-regen", "--points", "400", "--out", str(out)],
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True,
                            preexec_fn=None)
    lines = []
    while True:
        line = proc.stderr.readline()
        assert line, f"ended before solving: {''.join(lines)[-2000:]}"
        lines.append(line)
        if "subproblems" in line:
            break
    time.sleep(0.3)                   # into the front, most of whose time IPOPT runs
    os.killpg(proc.pid, signal.SIGINT)
    rest, err = proc.communicate(timeout=120)
    lines += err.splitlines(keepends=True)
    assert proc.returncode == 130, "".join(lines)[-2000:]
    assert lines[-1].strip() == "regenopt pareto: interrupted"
    # CasADi's own line on the interrupt it caught inside IPOPT is not shown
    assert not [line for line in lines if "KeyboardInterruptException" in line], lines[-5:]
    assert not out.exists() and list(tmp_path.iterdir()) == []
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)    # a process of the group still there?
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        raise AssertionError("a figure process outlived the command")


@pytest.mark.parametrize("given, expected", [(None, "1"), ("3", "3")])
def test_a_command_runs_one_blas_thread_unless_told(given, expected):
    """The command's process sets OPENBLAS_NUM_THREADS=1 before numpy and CasADi load (a
    second thread only spins on these small models), unless the environment sets it; called
    in a program that has loaded numpy, main leaves the environment alone."""
    code = ("import os, sys\nfrom regenopt.cli import main\n"
            "main(['evaluate', '--zuo2013-gr', '64e-7', '--speed-mph', '60', '--damping', "
            "'1388'])\nprint(os.environ.get('OPENBLAS_NUM_THREADS'))\n")
    env = {k: v for k, v in _env().items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == expected
    loaded = subprocess.run([sys.executable, "-c", "import numpy\n" + code],
                            capture_output=True, text=True, env=env, timeout=120)
    assert loaded.stdout.strip().splitlines()[-1] == str(given)
