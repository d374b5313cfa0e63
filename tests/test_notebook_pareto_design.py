"""The design notebook docs/notebooks/pareto_design.py runs top to bottom (jupytext+nbclient)."""

from __future__ import annotations

import pytest

from .conftest import execute_notebook


@pytest.mark.slow
def test_pareto_design_notebook_executes():
    outputs, images = execute_notebook("pareto_design")
    assert "evaluate" in outputs and "hypervolume" in outputs
    # figures are shown inline (the front and the design along it): importing regenopt
    # must not switch the kernel's inline backend to Agg (issue 14 item 5), one PNG each
    assert len(images) == 2, images
