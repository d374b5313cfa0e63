"""Zuo & Zhang (2013) reproduction: ``python -m studies.zuo2013 --out DIR``.

A thin entry point; the study is :mod:`regenopt.studies.zuo2013` (installed with the package,
also reachable as ``regenopt reproduce zuo2013``).
"""

from regenopt.studies.zuo2013 import main

__all__ = ["main"]
