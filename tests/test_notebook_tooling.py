"""Notebook tooling (issue 14 item 10): the ``[notebooks]`` extra installs what
``jupytext --to ipynb --execute`` and Jupyter need, and the README's command runs a notebook to
an ``.ipynb`` whose figures are inline PNG outputs."""

from __future__ import annotations

import re
import shlex
import shutil
import os
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _names(requirements: list[str]) -> set[str]:
    return {re.match(r"[A-Za-z0-9_.-]+", r).group(0).lower() for r in requirements}


def test_notebooks_extra_has_the_execution_and_jupyter_packages() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    # jupytext --execute runs nbconvert's ExecutePreprocessor (nbclient) on an ipykernel;
    # `notebook` is the Jupyter front end the README opens them with
    assert {"jupytext", "nbconvert", "nbclient", "ipykernel", "notebook"} <= _names(
        extras["notebooks"])


def _readme_command() -> list[str]:
    text = (ROOT / "README.md").read_text()
    found = set(re.findall(r"`(jupytext --to ipynb --execute [^`]*)`", text))
    assert found, "README names no `jupytext --to ipynb --execute ...` command"
    assert "pip install \".[notebooks]\"" in text
    return shlex.split(sorted(found)[0])


@pytest.mark.slow
def test_readme_command_runs_a_notebook_with_inline_figures(tmp_path: Path) -> None:
    pytest.importorskip("nbconvert")
    nbformat = pytest.importorskip("nbformat")
    jupytext = shutil.which("jupytext") or pytest.skip("no jupytext command")
    cmd = _readme_command()
    assert cmd[-1].startswith("docs/notebooks/") and "--run-path" in cmd
    # the README's command, on a copy of the load-resistance notebook (about 6 s)
    source = tmp_path / "load_resistance.py"
    shutil.copy(ROOT / "docs" / "notebooks" / "load_resistance.py", source)
    args = [jupytext, *cmd[1:-1], str(source)]
    args[args.index("--run-path") + 1] = str(ROOT)
    subprocess.run(args, cwd=ROOT, check=True, capture_output=True, timeout=300,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    nb = nbformat.read(tmp_path / "load_resistance.ipynb", as_version=4)
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
                 for o in c.get("outputs", []))
    assert images == 3           # plot_inductance, plot_sweep, plot_schedule
