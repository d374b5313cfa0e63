"""The harvesting gap of zuo2013-regen (``python -m studies.harvest_gap``).

Thin entry point: the study lives in :mod:`regenopt.studies.harvest_gap`.
"""

from regenopt.studies.harvest_gap import main

__all__ = ["main"]
