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
# # Designing a regenerative damper with a Pareto front
#
# A designer of a ball-screw electromagnetic shock absorber chooses the **load resistance**
# R_e the power converter emulates, the **screw lead** (motion amplification M = 2π/lead)
# and the **spring rate** k2. Each choice moves three quantities that pull against each
# other: ride comfort (ISO 2631-1 Wk-weighted RMS body acceleration), road handling (RMS
# dynamic/static tyre load) and the electrical power harvested at the load, under a
# rattle-space limit 3·σ_stroke ≤ 80 mm.
#
# This notebook walks through the reference problem `zuo2013-regen`: build it, solve the
# front with exact H2 indices and IPOPT, read the local trade-off rates, pick the knee
# design and check it independently with `regenopt evaluate`.
#
# Run it from the repository root (the test suite does).

# %%
# regenopt's figures are matplotlib Figure objects (the library never touches the backend);
# the inline backend shows each one that ends a cell, or one passed to display(fig)
# %matplotlib inline
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import regenopt as ro
from regenopt.optimize import get_problem, solve_front
from regenopt.optimize.plots import plot_design_along_front, plot_front_2d

# %% [markdown]
# ## 1. The problem
# The preset is the seed paper's mid-size car on an ISO 8608 class C road (geometric mean
# Gd(n0) = 256e-6 m³) at 60 mph, with the `ref-ballscrew` transducer (k_t = k_e = 0.1 N·m/A,
# R = 0.5 Ω, L = 2 mH, J = 3e-5 kg·m², c_p = 150 N·s/m). The same problem can be written as
# a TOML file (see `regenopt.optimize.problem`).

# %%
problem = get_problem("zuo2013-regen")
for v in problem.variables:
    print(f"{v.name:5s} in [{v.lower:g}, {v.upper:g}] {v.unit}{' (log)' if v.log else ''}")
for o in problem.objectives:
    print(f"{o.sense} {o.index} [{o.unit}]")
for c in problem.constraints:
    print("subject to", c.describe())
print("road intensity q =", problem.road.intensity(problem.speed), "m^2/s")

# %% [markdown]
# ## 2. The front
# `solve_front` builds one CasADi NLP (the model builder with the design variables as
# symbols, the covariance as constrained variables), solves the three anchors
# (lexicographically), then re-solves the same NLP for each Pascoletti–Serafini reference
# point, warm-started from its neighbour. Thirty points keep this notebook quick; the
# reference run of README and docs/benchmarks.md uses `regenopt pareto --points 100`.

# %%
front = solve_front(problem, method="nbi", points=30).nondominated()
stats = front.statistics
print(f"{len(front)} points, {len(front.failed)} failed, {stats['seconds']:.2f} s, "
      f"{stats['model_evaluations']} model evaluations")
print("hypervolume (reference 2.0 m/s^2, 0.5, 0 W):", round(front.hypervolume(), 4))

# %%
knee = front.knee()
fig, ax = plot_front_2d(front, "comfort_weighted_rms_m_s2", "power_electrical_W",
                        color="handling_rms", highlight=knee)
fig

# %%
fig, axes = plot_design_along_front(front)
fig

# %% [markdown]
# ## 3. Trade-off rates
# The Lagrange multipliers of each front point are the normal of the front; in physical
# units they say how much of one objective buys how much of another, the others held.
# For the knee design:

# %%
for name, rate in knee.tradeoff.items():
    if rate is not None:
        print(f"{name:70s} {rate: .4g}")

# %% [markdown]
# E.g. `d(power_electrical_W)/d(comfort_weighted_rms_m_s2)` is the electrical power (W)
# gained per m/s² of comfort given up, at constant handling.
#
# ## 4. The knee design, checked with `regenopt evaluate`
# The knee is the point farthest on the good side of the plane through the extreme points.
# We write its vehicle (k2) and transducer (lead) as TOML files and evaluate it with the
# command line — an independent run through the numeric model path.

# %%
print({k: round(v, 6) for k, v in knee.design.items()})
print({k: round(v, 5) for k, v in knee.objectives.items()})

folder = Path(tempfile.mkdtemp())
car, t = problem.vehicle, problem.suspension
(folder / "car.toml").write_text(
    f"[vehicle]\nm1 = {car.m1!r}\nm2 = {car.m2!r}\nk1 = {car.k1!r}\nk2 = {knee.design['k2']!r}\n")
(folder / "damper.toml").write_text(
    f"[transducer]\nk_e = {t.k_e!r}\nk_t = {t.k_t!r}\nR = {t.R!r}\nL = {t.L!r}\nJ = {t.J!r}\n"
    f"c_p = {t.c_p!r}\nlead = {knee.design['lead']!r}\n")
result = subprocess.run(
    [sys.executable, "-m", "regenopt", "evaluate", "--vehicle", str(folder / "car.toml"),
     "--transducer", str(folder / "damper.toml"), "--load-resistance",
     repr(knee.design["R_e"]), "--road", "C", "--speed-mph", "60", "--json"],
    capture_output=True, text=True, check=True)
checked = json.loads(result.stdout)
for index, value in knee.objectives.items():
    print(f"{index:28s} front {value:.8g}   evaluate {checked[index]:.8g}")
    assert abs(checked[index] - value) <= 1e-8 * abs(value)
print("3 sigma stroke:", round(3 * checked["stroke_rms_m"], 4), "m <= 0.08 m")
