"""The H2-optimal active bound vs passive and regenerative fronts (``python -m studies.active_bound``).

Thin entry point: the study lives in :mod:`regenopt.studies.active_bound`.
"""

from regenopt.studies.active_bound import main

__all__ = ["main"]
