"""Controlled regenerative dampers on the comfort × handling × power plane
(``python -m studies.controlled``).

Thin entry point: the study lives in :mod:`regenopt.studies.controlled`.
"""

from regenopt.studies.controlled import main

__all__ = ["main"]
