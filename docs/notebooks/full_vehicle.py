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
# # The full vehicle: four harvesters, two road tracks, comfort at the seats
#
# A car has four harvesters. Their energy is the sum of four corners that see two correlated
# road tracks, the rear wheels a wheelbase after the front ones; the passengers judge the ride
# in heave, pitch and roll at their seats. This notebook uses the full car of regenopt
# (docs/theory.md §11) on the preset `zuo2013-full-car` (the seed's corners under a mid-size
# sedan body; a, b, the inertias and the seats are representative values), ISO 8608 road
# classes, ISO 2631-1 weighting (Wk vertical, We on pitch and roll), and the `ref-ballscrew`
# harvester at every corner. Every analysis here is exact (Lyapunov equations with the exact
# wheelbase delay and an exact shaping filter of the left/right coherence), not a simulation.
#
# Run it from the repository root (the test suite does). The numbers the docs quote come from
# `python -m studies.full_car`; this notebook draws the same model.

# %%
# %matplotlib inline
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

import regenopt as ro

car = ro.get_vehicle("zuo2013-full-car")
quarter = ro.get_vehicle("zuo2013-midsize")
tr = ro.get_transducer("ref-ballscrew")
road = ro.Road.iso8608_class("C")
speed = ro.mph(60)


def every_corner(element):
    return {corner: element for corner in car.corner_names}


print(f"m_body = {car.m_body} kg, I_pitch = {car.I_pitch}, I_roll = {car.I_roll} kg m^2, "
      f"a = {car.a} m, b = {car.b} m, tracks {car.track_front}/{car.track_rear} m, "
      f"road tracks {car.road_tracks!r}")
print("seats:", car.point_positions)

# %% [markdown]
# ## 1. One evaluation
# One element for every corner or a mapping with the four corners. The result has the vehicle's
# indices (total powers, heave, pitch and roll at the CG, their We-weighted values, the worst
# corner's handling), each corner's and each seat's.

# %%
perf = ro.evaluate(car, every_corner(tr.with_load(5.0)), road, speed)
for name in ("power_electrical_W", "power_mechanical_W", "pitch_weighted_rms_rad_s2",
             "roll_weighted_rms_rad_s2", "handling_rms_worst"):
    print(f"{name:28s} {perf.indices[name]:9.4f} {ro.indices.unit_of(name)}")
for seat, values in perf.points.items():
    print(f"{seat:15s} Wk {values['comfort_weighted_rms_m_s2']:.4f} m/s^2, vibration total "
          f"value {values['vibration_total_value_m_s2']:.4f} m/s^2")
print("per corner electrical power [W]:",
      {c: round(perf.corners[c].power_electrical_W, 2) for c in car.corner_names})
q_four = 4 * ro.evaluate(quarter, tr.with_load(5.0), road, speed).power_electrical_W
print(f"four quarter cars: {q_four:.2f} W; the full car: {perf.power_electrical_W:.2f} W "
      f"({perf.power_electrical_W / q_four - 1:+.2%})")

# %% [markdown]
# ## 2. Four-corner energy vs speed and road class
# The harvested power grows in proportion to the road intensity q = 2π² Gd(n0) n0² V: with the
# speed and with the class (each ISO class has four times the Gd(n0) of the one before). The
# full car and four quarter cars differ by a few per cent at most (docs/theory.md §11).

# %%
speeds_mph = np.linspace(10.0, 90.0, 9)
classes = ("A", "B", "C", "D")
harvester = every_corner(tr.with_load(5.0))
energy = {c: np.array([ro.evaluate(car, harvester, ro.Road.iso8608_class(c),
                                   ro.mph(v)).power_electrical_W for v in speeds_mph])
          for c in classes}
four_quarters = np.array([4 * ro.evaluate(quarter, tr.with_load(5.0), road,
                                          ro.mph(v)).power_electrical_W for v in speeds_mph])

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
for c in classes:
    ax1.plot(speeds_mph, energy[c], marker="o", ms=3, label=f"class {c}")
ax1.set(xlabel="speed [mph]", ylabel="four-corner electrical power [W]", yscale="log")
ax1.legend(fontsize=8)
ax2.plot(speeds_mph, 100 * (energy["C"] / four_quarters - 1), marker="o", ms=3)
ax2.axhline(0.0, color="grey", lw=0.8)
ax2.set(xlabel="speed [mph]", ylabel="full car / (4 x quarter car) - 1 [%]")
ratios = [energy[b][-1] / energy[a][-1] for a, b in zip(classes, classes[1:])]
print("class-to-class ratio at 90 mph:", ", ".join(f"{r:.6f}" for r in ratios))
print(f"per mph on class C: {energy['C'][-1] / speeds_mph[-1]:.4f} W at 90 mph, "
      f"{energy['C'][0] / speeds_mph[0]:.4f} W at 10 mph")
dev = 100 * (energy["C"] / four_quarters - 1)
print(f"full car against four quarter cars on class C: {dev.min():+.3f} % to {dev.max():+.3f} %")
print(f"an hour at 60 mph on class C harvests {perf.power_electrical_W * 3600 / 1e3:.0f} kJ "
      f"= {perf.power_electrical_W / 1e3:.3f} kWh")

# %% [markdown]
# ## 3. Seat comfort: driver, rear passenger, vibration total value
# The seats feel the vertical acceleration z̈ − x θ̈ + y φ̈ (Wk); the vibration total value adds
# the We-weighted pitch and roll with the ISO 2631-1 seat-surface factors 0.4 and 0.63 m/rad.
# The rear passenger, 1 m behind the CG, sits where pitch adds to heave. The left/right model
# matters: on one road under both sides (correlated) the car does not roll at all.

# %%
damper = every_corner(ro.ViscousDamper(c=1388.0))
track_models = {"correlated": road, "isotropic": road,
                "independent": replace(road, cutoff=0.1)}   # independent tracks need a cutoff
seats = {}
for tracks, rd in track_models.items():
    p = ro.evaluate(replace(car, road_tracks=tracks), damper, rd, speed)
    seats[tracks] = p
    print(f"{tracks:12s} driver Wk {p.points['driver']['comfort_weighted_rms_m_s2']:.4f}, VTV "
          f"{p.points['driver']['vibration_total_value_m_s2']:.4f}; rear passenger Wk "
          f"{p.points['rear_passenger']['comfort_weighted_rms_m_s2']:.4f}, VTV "
          f"{p.points['rear_passenger']['vibration_total_value_m_s2']:.4f} m/s^2; roll We "
          f"{p.indices['roll_weighted_rms_rad_s2']:.4f} rad/s^2")

vtv = {seat: [] for seat in car.point_positions}
wk = {seat: [] for seat in car.point_positions}
for v in speeds_mph:
    p = ro.evaluate(car, damper, road, ro.mph(v))
    for seat in vtv:
        vtv[seat].append(p.points[seat]["vibration_total_value_m_s2"])
        wk[seat].append(p.points[seat]["comfort_weighted_rms_m_s2"])
fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
for seat, color in zip(vtv, ("C0", "C3")):
    ax.plot(speeds_mph, vtv[seat], color=color, label=f"{seat}: vibration total value")
    ax.plot(speeds_mph, wk[seat], "--", color=color, label=f"{seat}: Wk vertical only")
ax.set(xlabel="speed [mph]", ylabel="[m/s^2]", title="passive c = 1388 N s/m, class C, isotropic")
ax.legend(fontsize=7)
print("rear passenger / driver VTV over 10-90 mph:",
      f"{min(np.divide(vtv['rear_passenger'], vtv['driver'])):.3f} to "
      f"{max(np.divide(vtv['rear_passenger'], vtv['driver'])):.3f}")

# %% [markdown]
# ## 4. The front/rear design split
# Per axle load resistance (left = right), on a grid: the total electrical power of the four
# harvesters against the driver's and the rear passenger's vibration total value. A low load
# resistance is a stiff damper (c_eq = M² k_e k_t/(R + R_e) plus c_p).

# %%
loads = np.geomspace(1.0, 20.0, 9)
keys = ("power_electrical_W", "driver.vibration_total_value_m_s2",
        "rear_passenger.vibration_total_value_m_s2", "handling_rms_worst")
maps = {k: np.empty((loads.size, loads.size)) for k in keys}
for i, r_rear in enumerate(loads):
    for j, r_front in enumerate(loads):
        design = {"front_left": tr.with_load(r_front), "front_right": tr.with_load(r_front),
                  "rear_left": tr.with_load(r_rear), "rear_right": tr.with_load(r_rear)}
        flat = ro.evaluate(car, design, road, speed).flat()
        for k in keys:
            maps[k][i, j] = flat[k]

fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
for ax, key in zip(axes, keys[:3]):
    cs = ax.contourf(loads, loads, maps[key], levels=12, cmap="viridis")
    fig.colorbar(cs, ax=ax)
    ax.set(xscale="log", yscale="log", xlabel="front R_e [Ohm]", ylabel="rear R_e [Ohm]",
           title=f"{key}\n[{ro.indices.unit_of(key)}]")
    ax.title.set_fontsize(8)

power = maps["power_electrical_W"]
k = np.unravel_index(np.argmax(power), power.shape)
print(f"most electrical power at front R_e = {loads[k[1]]:.2f}, rear R_e = {loads[k[0]]:.2f} "
      f"Ohm: {power[k]:.2f} W, driver VTV {maps[keys[1]][k]:.4f} m/s^2")
for seat_key in keys[1:3]:
    b = np.unravel_index(np.argmin(maps[seat_key]), power.shape)
    print(f"best {seat_key.split('.')[0]} VTV at front R_e = {loads[b[1]]:.2f}, rear R_e = "
          f"{loads[b[0]]:.2f} Ohm: {maps[seat_key][b]:.4f} m/s^2 with {power[b]:.2f} W")

# the trade-off: the designs of the grid no other design beats in both power and driver VTV
pts = np.column_stack([power.ravel(), maps[keys[1]].ravel()])
front_mask = [not np.any((pts[:, 0] >= p0) & (pts[:, 1] <= p1) & ((pts[:, 0] > p0) | (pts[:, 1] < p1)))
              for p0, p1 in pts]
front = pts[front_mask]
front = front[np.argsort(front[:, 0])]
fig, ax = plt.subplots(figsize=(6, 3.6), constrained_layout=True)
ax.scatter(pts[:, 0], pts[:, 1], s=8, color="0.6", label="grid")
ax.plot(front[:, 0], front[:, 1], "C3o-", ms=4, label="non-dominated")
ax.set(xlabel="four-corner electrical power [W]", ylabel="driver VTV [m/s^2]")
ax.legend(fontsize=8)
print(f"{len(front)} non-dominated designs of {len(pts)}: from {front[0, 0]:.2f} W at VTV "
      f"{front[0, 1]:.4f} to {front[-1, 0]:.2f} W at VTV {front[-1, 1]:.4f} m/s^2")

# %% [markdown]
# Along the non-dominated designs more power costs comfort: the power peaks at moderate loads
# (a damper of about the right stiffness), the seats prefer other ones. The optimiser
# (`regenopt pareto`) finds the continuous front; this grid shows its shape and that the two
# axles need not be the same.
