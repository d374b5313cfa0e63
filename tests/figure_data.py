"""Read back what a figure shows: the Figure objects a command saves and the data of their lines.

Figure tests compare these arrays with the numbers the figure should show (a closed form, or
the result file written beside it), instead of the size of the PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import regenopt.io


def capture_figures(monkeypatch: Any, module: Any) -> dict[str, Any]:
    """Record every figure ``module.save_figure`` saves, by file name (the file is still written).

    ``module`` is the module whose global ``save_figure`` writes the figures (a study, a CLI
    command, or :mod:`regenopt.io` for code that calls ``regenopt.io.save_figure``).
    """
    figures: dict[str, Any] = {}
    real = regenopt.io.save_figure

    def save(fig: Any, path: Any, **kwargs: Any) -> Path:
        figures[Path(path).name] = fig
        return real(fig, path, **kwargs)

    monkeypatch.setattr(module, "save_figure", save)
    return figures


def lines(ax: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The labelled lines of ``ax``: label -> (x, y) as float arrays (unlabelled lines left out)."""
    out = {}
    for line in ax.get_lines():
        label = line.get_label()
        if not label.startswith("_"):
            out[label] = (np.asarray(line.get_xdata(), dtype=float),
                          np.asarray(line.get_ydata(), dtype=float))
    return out


def line_starting(ax: Any, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """The one labelled line of ``ax`` whose label starts with ``prefix``: (x, y)."""
    found = [xy for label, xy in lines(ax).items() if label.startswith(prefix)]
    assert len(found) == 1, (prefix, list(lines(ax)))
    return found[0]
