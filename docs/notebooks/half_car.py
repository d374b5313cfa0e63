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
# # The half car: front and rear, pitch, four-corner power and the wheelbase delay
#
# A quarter car cannot answer the questions a vehicle raises: the front and rear suspensions
# may differ, the body pitches, the driver does not sit over an axle, and the rear wheel runs
# over the front wheel's road a wheelbase later. This notebook uses the pitch-plane half car
# of regenopt (docs/theory.md §6–§10) on the preset `zuo2013-half-car` (the seed's corners
# under a mid-size sedan body; a, b and I_pitch are representative values) on an ISO 8608
# class C road, with ISO 2631-1 Wk comfort weighting.
#
# Run it from the repository root (the test suite does). Every number the docs quote comes
# from `python -m studies.half_car`; this notebook draws the same model.

# %%
# %matplotlib inline
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

import regenopt as ro

car = ro.get_vehicle("zuo2013-half-car")
road = ro.Road.iso8608_class("C")
speed = ro.mph(60)
print(f"m_body = {car.m_body} kg, I_pitch = {car.I_pitch} kg m^2, a = {car.a} m, b = {car.b} m")
print(f"dynamic index {car.dynamic_index:.3f}, body shares front {car.body_share('front'):.1f} kg,"
      f" rear {car.body_share('rear'):.1f} kg, driver at x = {car.point_positions['driver']} m")

# %% [markdown]
# ## 1. One evaluation
# `evaluate` takes one suspension for all corners or one per axle; a half car gives a
# `VehiclePerformance`: vehicle indices (total powers, heave and pitch at the CG, worst
# handling), the corners' indices (the quarter car's keys) and the named points' (the driver).

# %%
tr = ro.get_transducer("ref-ballscrew")
perf = ro.evaluate(car, {"front": tr.with_load(4.0), "rear": tr.with_load(6.0)}, road, speed)
for name in ("power_mechanical_W", "power_electrical_W", "pitch_accel_rms_rad_s2",
             "handling_rms_worst"):
    print(f"{name:28s} {perf.indices[name]:.4f} {ro.indices.unit_of(name)}")
print("driver comfort", round(perf.points["driver"]["comfort_weighted_rms_m_s2"], 4), "m/s^2")
print("front handling", round(perf.corners["front"].handling_rms, 4),
      " rear handling", round(perf.corners["rear"].handling_rms, 4))

# %% [markdown]
# ## 2. The front/rear trade-off
# A map over the load resistances of the two axles (ref-ballscrew transducers): comfort at the
# driver's seat, the worst axle's handling and the total electrical power of the half car.

# %%
loads = np.geomspace(1.0, 20.0, 9)
maps = {k: np.empty((loads.size, loads.size)) for k in
        ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst", "power_electrical_W",
         "pitch_accel_rms_rad_s2")}
for i, r_rear in enumerate(loads):
    for j, r_front in enumerate(loads):
        flat = ro.evaluate(car, {"front": tr.with_load(r_front), "rear": tr.with_load(r_rear)},
                           road, speed).flat()
        for k in maps:
            maps[k][i, j] = flat[k]

fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
for ax, key in zip(axes, ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst",
                          "power_electrical_W")):
    cs = ax.contourf(loads, loads, maps[key], levels=12, cmap="viridis")
    fig.colorbar(cs, ax=ax)
    ax.set(xscale="log", yscale="log", xlabel="front R_e [Ohm]", ylabel="rear R_e [Ohm]",
           title=f"{ro.indices.label_of(key)}\n[{ro.indices.unit_of(key)}]")
    ax.title.set_fontsize(8)

best = np.unravel_index(np.argmin(maps["driver.comfort_weighted_rms_m_s2"]),
                        maps["power_electrical_W"].shape)
print(f"best driver comfort on the grid at front R_e = {loads[best[1]]:.2f}, rear R_e = "
      f"{loads[best[0]]:.2f} Ohm: {maps['driver.comfort_weighted_rms_m_s2'][best]:.4f} m/s^2, "
      f"{maps['power_electrical_W'][best]:.1f} W")
k = np.unravel_index(np.argmax(maps["power_electrical_W"]), maps["power_electrical_W"].shape)
print(f"most electrical power at front R_e = {loads[k[1]]:.2f}, rear R_e = {loads[k[0]]:.2f} "
      f"Ohm: {maps['power_electrical_W'][k]:.1f} W")

# %% [markdown]
# A low load resistance is a stiff damper (c_eq = M² k_e k_t/(R + R_e) plus c_p). The
# electrical power is largest at a moderate load on both axles; on this grid the driver's
# comfort is best with a stiff front and a soft rear, a design a quarter car cannot express.
# Worst-axle handling is the larger of two corners' values, so its map has a kink where they
# are equal; on this grid it grows as either axle is made softer.

# %% [markdown]
# ## 3. Pitch
# The seat 0.2 m behind the CG feels z̈ − x θ̈. Along the body the RMS vertical acceleration
# (unweighted) is smallest a little ahead of the CG (about 0.24 m for this preset at 60 mph)
# and grows towards the axles, most towards the rear, where the pitch adds to the heave. With
# the I_pitch of dynamic index 1 (dashed) the values over the axles are exactly the two quarter
# cars' body accelerations.

# %%
damper = ro.ViscousDamper(c=1388.0)
xs = np.linspace(-car.b, car.a, 271)   # 1 cm steps
fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
for I_pitch, style in ((car.I_pitch, "-"), (car.m_body * car.a * car.b, "--")):
    variant = replace(car, I_pitch=I_pitch)
    system = ro.build_model(variant, damper, road, speed)
    X = ro.covariance(system)
    C = np.asarray(system.C)
    heave = C[system.output_index("body_acceleration")]
    pitch = C[system.output_index("pitch_acceleration")]
    rms = [np.sqrt((heave - x * pitch) @ X @ (heave - x * pitch)) for x in xs]
    ax.plot(xs, rms, style, label=f"I_pitch = {I_pitch:.0f} kg m^2 "
            f"(index {I_pitch / (car.m_body * car.a * car.b):.2f})")
    print(f"I_pitch = {I_pitch:.0f}: smallest RMS {min(rms):.4f} m/s^2 at x = "
          f"{xs[int(np.argmin(rms))]:+.2f} m; over the axles {rms[-1]:.4f} (front), "
          f"{rms[0]:.4f} (rear) m/s^2")
ax.axvline(car.point_positions["driver"], color="grey", lw=0.8)
ax.set(xlabel="x ahead of the CG [m]", ylabel="RMS vertical acceleration [m/s^2]")
ax.legend(fontsize=8)

# %% [markdown]
# ## 4. Four-corner power vs speed
# Here a four-wheel vehicle is counted as two half cars, which is exactly the full car on fully
# correlated left/right tracks (on the isotropic and independent track models of the full car
# it harvests a little less: docs/theory.md §11, docs/notebooks/full_vehicle.py). Karnopp's
# k1 q/2 per wheel would give 4 k1 q/2: it is close but not exact with the delay (docs/theory.md
# §8), and exact without it.

# %%
def no_delay(system):
    """The same model with the rear wheel seeing the road at the same time as the front."""
    return replace(system, noise=replace(system.noise, delays=(0.0, 0.0)))


def indices(system):
    return ro.indices_from_covariance(system, ro.covariance(system))


speeds = np.linspace(2.0, 40.0, 39)
rows = []
for v in speeds:
    system = ro.build_model(car, damper, road, float(v))
    with_delay, without = indices(system), indices(no_delay(system))
    rows.append((2 * with_delay["power_mechanical_W"], 2 * without["power_mechanical_W"],
                 4 * car.front.k1 * road.intensity(float(v)) / 2,
                 with_delay["pitch_accel_rms_rad_s2"], without["pitch_accel_rms_rad_s2"],
                 with_delay["driver.comfort_weighted_rms_m_s2"],
                 without["driver.comfort_weighted_rms_m_s2"]))
rows = np.array(rows)

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6), constrained_layout=True)
ax1.plot(speeds, rows[:, 0], label="four corners, with the delay")
ax1.plot(speeds, rows[:, 2], "--", label="4 k1 q/2 (Karnopp, = without the delay)")
ax1.set(xlabel="speed [m/s]", ylabel="mean power [W]")
ax1.legend(fontsize=8)
ax2.plot(speeds, 100 * (rows[:, 0] / rows[:, 2] - 1))
ax2.axhline(0.0, color="grey", lw=0.8)
ax2.set(xlabel="speed [m/s]", ylabel="P / (4 k1 q/2) - 1 [%]")
print("without the delay, max |P/Karnopp - 1| =",
      f"{np.max(np.abs(rows[:, 1] / rows[:, 2] - 1)):.1e}")
print("with the delay, P/Karnopp - 1 from", f"{np.min(rows[:, 0] / rows[:, 2] - 1):+.2e} to "
      f"{np.max(rows[:, 0] / rows[:, 2] - 1):+.2e}")

# %% [markdown]
# ## 5. The effect of the wheelbase delay
# Without the delay both wheels get the same input at once: the body is driven mostly in
# heave and pitches only through the asymmetry of the car (a ≠ b). The delay τ = (a + b)/V
# turns part of the excitation into pitch: on 2–40 m/s the pitch acceleration is 3.9–5.1 times
# the undelayed one, while the driver, close to the CG, feels less (the heave inputs of the two
# axles no longer add in phase at every frequency).

# %%
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6), constrained_layout=True)
ax1.plot(speeds, rows[:, 3], label="with the delay")
ax1.plot(speeds, rows[:, 4], "--", label="without")
ax1.set(xlabel="speed [m/s]", ylabel="RMS pitch acceleration [rad/s^2]")
ax1.legend(fontsize=8)
ax2.plot(speeds, rows[:, 5], label="with the delay")
ax2.plot(speeds, rows[:, 6], "--", label="without")
ax2.set(xlabel="speed [m/s]", ylabel="driver's Wk-weighted RMS [m/s^2]")
ax2.legend(fontsize=8)
k = int(np.argmin(np.abs(speeds - 26.0)))
ratio = rows[:, 3] / rows[:, 4]
print(f"pitch with / without the delay: {ratio.min():.2f} to {ratio.max():.2f} times; driver "
      f"lower with the delay at {np.sum(rows[:, 5] < rows[:, 6])} of {speeds.size} speeds")
print(f"at {speeds[k]:.0f} m/s: pitch {rows[k, 3]:.3f} vs {rows[k, 4]:.3f} rad/s^2, driver "
      f"{rows[k, 5]:.3f} vs {rows[k, 6]:.3f} m/s^2 (with / without the delay)")
