"""The sweep notebook docs/notebooks/sweep.py runs top to bottom (jupytext + nbclient): a
10^6-design sweep, slices, the carpet plot and the robust against the nominal front."""

from __future__ import annotations

import re

import pytest

from .conftest import execute_notebook


@pytest.mark.slow
def test_sweep_notebook_executes():
    pytest.importorskip("xarray")
    pytest.importorskip("distributed")
    outputs, images = execute_notebook("sweep")
    n = int(re.search(r"^(\d+) designs in", outputs, flags=re.M).group(1))
    assert n == 10**6
    assert len(images) == 2, images           # the carpet plot and the two fronts
    nominal, robust = (float(x) for x in re.findall(
        r"non-dominated designs, power up to ([0-9.]+) W", outputs))
    assert nominal > 0 and robust > 0
    low, high = (float(x) for x in re.search(
        r"90 % quantile of comfort is ([0-9.]+) to ([0-9.]+) % above", outputs).groups())
    # a 90 % quantile of an index driven by symmetric spreads lies above its nominal value
    assert 0 < low <= high
    kept, feasible = (int(x) for x in re.search(
        r"keeps (\d+) of the (\d+) nominally feasible", outputs).groups())
    assert 0 < kept <= feasible
