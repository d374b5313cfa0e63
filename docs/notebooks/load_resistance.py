# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Choosing the load resistance of a regenerative damper
#
# The power converter of an electromagnetic damper emulates a load resistance R_e. This
# notebook chooses it for the reference ball-screw transducer (`ref-ballscrew`: k_e = k_t =
# 0.1, R = 0.5 Ω, L = 2 mH, J = 3e-5 kg m², c_p = 150 N s/m, lead 10 mm) in the
# `zuo2013-midsize` quarter car, per corner, on ISO 8608 roads. Every number below is computed
# by the cells themselves; the full study is `python -m studies.load_resistance`.

# %%
import regenopt as ro
from regenopt.resistance import (
    Limits, OperatingMix, analyse_resistance, closed_form_resistance, inductance_departure,
    power_optimal_resistance, resistance_sweep, select_load_resistance,
)
from regenopt.resistance_plots import plot_inductance, plot_schedule, plot_sweep

# regenopt's figures are matplotlib Figure objects (the library never touches the backend);
# the inline backend shows each one that ends a cell, or one passed to display(fig)
# %matplotlib inline

car = ro.get_vehicle("zuo2013-midsize")
t = ro.TRANSDUCER_PRESETS["ref-ballscrew"]
road_c, v60 = ro.Road.iso8608_class("C"), ro.mph(60)

# %% [markdown]
# ## 1. The power optimum, and the closed form it must meet at L = 0
#
# With L = 0 the transducer is a viscous damper and the share of the road power reaching the
# load is maximised by R_e* = √(R² + R M² k_e k_t / c_p), independent of car, road and speed.
# The exact model (with J and, here, L = 0) must find the same number.

# %%
import dataclasses

t0 = dataclasses.replace(t, L=0.0)
exact0 = power_optimal_resistance(car, t0, road_c, v60)
print(f"closed form      R_e* = {closed_form_resistance(t0):.8f} Ohm")
print(f"exact, L = 0     R_e* = {exact0.load_resistance_ohm:.8f} Ohm")
exact = power_optimal_resistance(car, t, road_c, v60)
print(f"exact, L = 2 mH  R_e* = {exact.load_resistance_ohm:.8f} Ohm "
      f"({100 * (exact.load_resistance_ohm / closed_form_resistance(t) - 1):+.3f} %), "
      f"P_e = {exact.power_electrical_W:.2f} W per corner")

# %% [markdown]
# How far the inductance moves the optimum: the electrical time constant L/(R + R_e) ≈ 0.5 ms
# is far above the suspension band, so at 2 mH the shift is a few hundredths of a percent and
# using the closed form costs almost nothing; the shift grows roughly as L².

# %%
dep = inductance_departure(car, t, road_c, v60, [0.0, 1e-3, 2e-3, 5e-3, 2e-2, 5e-2], n_grid=31)
fig = plot_inductance(dep)
fig

# %% [markdown]
# ## 2. Limits and the binding constraint
#
# Travel, the machine's current rating and the converter's voltage limit R_e from both sides:
# a low R_e damps hard (large current), a high R_e damps little (large stroke, high voltage).

# %%
limits = Limits(max_stroke_3sigma=0.040, max_current_rms=8.0, max_voltage_rms=48.0)
sweep = resistance_sweep(car, t, OperatingMix.single(road_c, v60), limits=limits, n=81,
                         n_grid=41)
print(sweep.choice.summary())
fig = plot_sweep(sweep)
fig

# %% [markdown]
# When the limits cannot all hold, the answer says which ones conflict and where each holds:

# %%
bad = select_load_resistance(car, t, road_c, v60,
                             limits=Limits(max_stroke_3sigma=0.030, max_current_rms=8.0),
                             n_grid=41)
print(bad.feasible, bad.conflicting_limits)
print(bad.summary())

# %% [markdown]
# ## 3. One fixed R_e for a mix of roads and speeds, and a schedule
#
# All mean squares of this linear model scale with the road intensity q, so the power
# optimum is the same R_e everywhere; the limits bind first on the roughest road at the
# highest speed, and that condition sets the best *fixed* R_e. A converter that switches R_e
# recovers the power elsewhere. A small grid here (the study uses A-D x 30-80 mph):

# %%
mix = OperatingMix.grid(["B", "C", "D"], [ro.mph(v) for v in (30, 50, 70)],
                        road_weights=[0.5, 0.35, 0.15], share="distance")
analysis = analyse_resistance(car, t, mix, limits=Limits(max_stroke_3sigma=0.080),
                              n=61, n_grid=31)
sched = analysis.schedule
print(analysis.choice.summary())
print(f"schedule: {sched.scheduled_power_W:.2f} W vs fixed {sched.fixed_power_W:.2f} W per "
      f"corner, +{100 * sched.gain_fraction:.2f} %; "
      f"{sched.scheduled_energy_per_km_Wh:.3f} vs {sched.fixed_energy_per_km_Wh:.3f} Wh/km")
header, rows = sched.table()
for row in rows:
    print(f"{row[0]:<28} R_e = {row[6]:6.3f} Ohm  P_e = {row[7]:7.2f} W  "
          f"binding: {row[9] or '-'}")

# %%
fig = plot_schedule(sched)
fig

# %% [markdown]
# ## 4. The half car: one R_e per axle
#
# On the `zuo2013-half-car` (the same corners, a = 1.2 m, b = 1.5 m, I_pitch = 1200 kg m²) the
# two axles interact through the body's pitch, and the rear wheel sees the front wheel's road
# (a + b)/V later. `select_load_resistance` then chooses one R_e per axle, maximising the
# total electrical power; stroke, current, voltage and handling limits hold at each corner, a
# comfort limit at the driver's seat (or `comfort_at="cg"`). The binding limit names its
# corner. A coarse 9 × 9 grid here (the command's default is 17 per axle; its `--out` draws
# the power over the grid with `regenopt.resistance_plots.plot_axle_map`):

# %%
half = ro.get_vehicle("zuo2013-half-car")
axles = select_load_resistance(half, t, road_c, v60, limits=Limits(max_stroke_3sigma=0.045),
                               weighting=None, n_grid=9)
print(axles.summary())
