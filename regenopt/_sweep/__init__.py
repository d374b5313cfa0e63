"""Sweeps: every index for grids and samples of designs x conditions, on Dask, as xarray.

The public names are attributes of :mod:`regenopt`: :func:`regenopt.sweep` (run a sweep,
return an :class:`xarray.Dataset`), :func:`regenopt.load_sweep` (read a sweep file) and
:class:`regenopt.SweepSpec`. The command is ``regenopt sweep SPEC.toml --out RESULT``;
docs/sweep.md describes the file, the result and how runs resume.

Examples
--------
>>> import regenopt as ro
>>> ds = ro.sweep({"roads": ["C"], "speeds_mph": [60], "transducer": "ref-ballscrew",
...                "axes": {"R_e": {"values": [2.0, 5.0, 20.0]}}}, workers=0)
>>> ds["power_electrical_W"].dims
('R_e', 'road', 'speed')
>>> perf = ro.evaluate(ro.get_vehicle("zuo2013-midsize"),
...                    ro.get_transducer("ref-ballscrew").with_load(5.0),
...                    ro.Road.iso8608_class("C"), ro.mph(60))
>>> bool(abs(float(ds.power_electrical_W.sel(R_e=5.0, road="C")[0]) / perf.power_electrical_W
...          - 1) < 1e-10)
True
"""

from ._run import INSTALL_HINT, STORE_SUFFIXES, nondominated, sweep
from ._spec import SweepSpec, load_sweep, sweep_spec

__all__ = ["sweep", "load_sweep", "sweep_spec", "SweepSpec", "nondominated", "INSTALL_HINT",
           "STORE_SUFFIXES"]
