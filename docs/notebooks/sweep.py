# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Sweeps: a million designs, sliced with xarray, and a design that stays good
#
# A Pareto front answers "what is the best trade-off?" for one operating condition; a design
# study often wants the whole map: every index for every combination of load resistance,
# ball-screw lead and spring over the roads and speeds a car sees, and the design that stays
# good when the payload and the tyre stiffness change. `regenopt.sweep` (and the command
# `regenopt sweep SPEC.toml --out RESULT`) evaluates such sweeps in chunks of designs, on
# Dask workers when the `[distributed]` extra is installed, and returns an `xarray.Dataset`
# (docs/sweep.md).
#
# The model: the seed's mid-size quarter car with the `ref-ballscrew` transducer (inductance
# and rotor inertia included), ISO 2631-1 Wk comfort weighting, ISO 8608 class C at 60 mph.
# Run it from the repository root (the test suite does).

# %%
# %matplotlib inline
import time

import matplotlib.pyplot as plt
import numpy as np

import regenopt as ro

spec = {
    "vehicle": "zuo2013-midsize",
    "transducer": "ref-ballscrew",
    "roads": ["C"],
    "speeds_mph": [60],
    "chunk_size": 50000,
    "axes": {
        "R_e": {"start": 0.5, "stop": 50.0, "num": 100, "scale": "log"},
        "lead": {"start": 0.005, "stop": 0.02, "num": 100},
        "k2": {"start": 10e3, "stop": 40e3, "num": 100},
    },
    "limits": [{"index": "stroke_rms_m", "factor": 3.0, "upper": 0.08}],
    "objectives": [{"index": "comfort_weighted_rms_m_s2"}, {"index": "power_electrical_W"}],
}
t0 = time.perf_counter()
# two Dask workers in this process (threads); a LocalCluster of processes is the default
ds = ro.sweep(spec, workers=2, processes=False)
print(f"{ds['stable'].size} designs in {time.perf_counter() - t0:.0f} s; "
      f"{int(ds.feasible.sum())} feasible, {int(ds.pareto.sum())} non-dominated")
print(dict(ds.sizes))

# %% [markdown]
# ## Slicing
#
# Every index is a variable with its unit; coordinates are in SI units (the lead in metres,
# the speed in m/s). Select by label, reduce over axes, or go to pandas.

# %%
cell = ds.sel(R_e=5.0, lead=0.01, k2=20e3, method="nearest").squeeze()
print(f"R_e = {float(cell.R_e):.3g} Ohm, lead = {float(cell.lead) * 1e3:.1f} mm, "
      f"k2 = {float(cell.k2):.0f} N/m: P_el = {float(cell.power_electrical_W):.2f} "
      f"{ds.power_electrical_W.attrs['units']}, comfort "
      f"{float(cell.comfort_weighted_rms_m_s2):.3f} "
      f"{ds.comfort_weighted_rms_m_s2.attrs['units']}")
best = ds.power_electrical_W.where(ds.feasible).squeeze()
where = best.argmax(dim=["R_e", "lead", "k2"])
print("most electrical power within 3 sigma stroke <= 80 mm: "
      + ", ".join(f"{k} = {float(ds[k][v]):.4g}" for k, v in where.items())
      + f": {float(best.max()):.2f} W")
frame = ds[["power_electrical_W", "comfort_weighted_rms_m_s2", "pareto"]].squeeze(
    drop=True).to_dataframe()
print(frame[frame.pareto].sort_values("comfort_weighted_rms_m_s2").head())

# %% [markdown]
# ## A carpet plot over lead x R_e
#
# At the spring of the preset (k2 nearest 20 kN/m): the electrical power and the comfort
# index over the two transducer parameters. Power peaks along a ridge where the transducer's
# damping M² k_e k_t / (R + R_e) matches the car; comfort prefers light damping.

# %%
plane = ds.sel(k2=20e3, method="nearest").squeeze()
fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
for ax, name in zip(axes, ("power_electrical_W", "comfort_weighted_rms_m_s2")):
    z = plane[name].transpose("lead", "R_e")
    c = ax.contourf(plane.R_e, plane.lead * 1e3, z, levels=20)
    ax.contour(plane.R_e, plane.lead * 1e3, plane.feasible.transpose("lead", "R_e"),
               levels=[0.5], colors="w", linewidths=1.5)
    ax.set_xscale("log")
    ax.set_xlabel("R_e [Ohm]")
    ax.set_ylabel("lead [mm]")
    ax.set_title(f"{name} [{ds[name].attrs['units']}] (white: stroke limit)")
    fig.colorbar(c, ax=ax)
plt.show()

# %% [markdown]
# ## Robust against nominal
#
# The payload changes the body mass (m2 normal, 10 % standard deviation) and the tyre
# pressure the tyre stiffness (k1 uniform within ±10 %). Each design is evaluated at the same
# 32 seeded draws; the sweep reports the mean, standard deviation, 90 % quantile and worst
# case of every index. The robust front (mean power against the 90 % quantile of comfort,
# worst-case stroke within the limit) lies to the right of the nominal one: one drive in ten
# is noticeably less comfortable than the nominal design promises, and the worst-case stroke
# limit removes designs that are feasible only at the nominal payload.

# %%
robust = {
    **spec,
    "axes": {"R_e": {"start": 0.5, "stop": 50.0, "num": 60, "scale": "log"},
             "lead": {"start": 0.005, "stop": 0.02, "num": 16}},
    "uncertain": {"samples": 32, "seed": 1, "quantile": 0.9,
                  "m2": {"distribution": "normal", "relative_std": 0.1},
                  "k1": {"distribution": "uniform", "relative": 0.1}},
    "limits": [{"index": "stroke_rms_m_worst", "factor": 3.0, "upper": 0.08}],
    "objectives": [{"index": "comfort_weighted_rms_m_s2_q90"},
                   {"index": "power_electrical_W_mean"}],
}
rb = ro.sweep(robust, workers=0).squeeze(drop=True)
nominal = ro.sweep({**robust, "uncertain": {}, "limits": spec["limits"],
                    "objectives": spec["objectives"]}, workers=0).squeeze(drop=True)
fig, ax = plt.subplots(figsize=(6, 4))
for data, comfort, power, label in (
        (nominal, "comfort_weighted_rms_m_s2", "power_electrical_W", "nominal"),
        (rb, "comfort_weighted_rms_m_s2_q90", "power_electrical_W_mean", "robust")):
    front = data.where(data.pareto).stack(d=("R_e", "lead")).dropna("d", subset=[power])
    order = np.argsort(front[comfort].values)
    ax.plot(front[comfort].values[order], front[power].values[order], "o-", ms=3,
            label=f"{label}: {power} vs {comfort}")
    print(f"{label}: {front.sizes['d']} non-dominated designs, power up to "
          f"{float(front[power].max()):.1f} W")
front = rb.where(rb.pareto).stack(d=("R_e", "lead")).dropna(
    "d", subset=["power_electrical_W_mean"])
worse = front.comfort_weighted_rms_m_s2_q90 / front.comfort_weighted_rms_m_s2 - 1
gain = front.power_electrical_W_mean / front.power_electrical_W - 1
print(f"along the robust front the 90 % quantile of comfort is {100 * float(worse.min()):.1f} "
      f"to {100 * float(worse.max()):.1f} % above the nominal value, the mean power "
      f"{100 * float(gain.min()):+.1f} % from it; the worst-case stroke limit keeps "
      f"{int(rb.feasible.sum())} of the {int(nominal.feasible.sum())} nominally feasible designs")
ax.set_xlabel("comfort (Wk-weighted RMS) [m/s^2]")
ax.set_ylabel("electrical power [W]")
ax.legend(fontsize=7)
plt.show()
