"""The design notebook docs/notebooks/pareto_design.py runs top to bottom (jupytext+nbclient)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_pareto_design_notebook_executes():
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    nb = jupytext.read(ROOT / "docs" / "notebooks" / "pareto_design.py")
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(ROOT)}})
    client.execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                      for o in c.get("outputs", []))
    assert "evaluate" in outputs and "hypervolume" in outputs
    # figures are shown inline (the front and the design along it): importing regenopt
    # must not switch the kernel's inline backend to Agg (issue 14 item 5), one PNG each
    images = [c.source.splitlines()[0] for c in nb.cells if c.cell_type == "code"
              for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) == 2, images
