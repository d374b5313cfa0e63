"""Shared fixtures: the seed's nominal car, a few random valid designs, a private kernel cache,
the notebook runner."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from regenopt.params import QuarterCar  # noqa: E402

#: Seed §3 nominal car (Zuo & Zhang 2013).
SEED_CAR = dict(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
SEED_DAMPING = 1388.0


@pytest.fixture
def seed_car() -> QuarterCar:
    return QuarterCar(**SEED_CAR)


@pytest.fixture(scope="module")
def kernel_cache(tmp_path_factory):
    """A cache directory of a test module's own (module scope) (the user's cache stays untouched)."""
    path = tmp_path_factory.mktemp("regenopt-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REGENOPT_CACHE_DIR", str(path))
        yield path


def random_vehicles(n: int, seed: int) -> list[QuarterCar]:
    """``n`` random but physically plausible quarter cars (log-uniform around the seed's)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        f = np.exp(rng.uniform(np.log(0.3), np.log(3.0), size=4))
        out.append(QuarterCar(m1=SEED_CAR["m1"] * f[0], m2=SEED_CAR["m2"] * f[1],
                              k1=SEED_CAR["k1"] * f[2], k2=SEED_CAR["k2"] * f[3]))
    return out


def execute_notebook(name: str) -> tuple[str, list[str]]:
    """Run ``docs/notebooks/NAME.py`` top to bottom (jupytext + nbclient, from the repository
    root) and return its printed text and the first source line of each cell output that is a
    PNG image (skips when jupytext or nbclient is missing)."""
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    root = Path(__file__).resolve().parents[1]
    nb = jupytext.read(root / "docs" / "notebooks" / f"{name}.py")
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(root)}}).execute()
    cells = [c for c in nb.cells if c.cell_type == "code"]
    text = "".join(o.get("text", "") for c in cells for o in c.get("outputs", []))
    images = [c.source.splitlines()[0] for c in cells for o in c.get("outputs", [])
              if "image/png" in o.get("data", {})]
    return text, images
