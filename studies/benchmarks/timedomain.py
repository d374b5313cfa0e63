"""Time-domain throughput: road synthesis and simulation (a script, not a test).

Targets of issue 6:

* a 10 km ISO 8608 profile at 1 cm spacing (10⁶ samples) in under 1 s, at least 100x faster
  than the O(N·K) harmonic-superposition loop of the ``roadprofile`` package (PyPI,
  ``RoadProfile.generate``: one ``np.sum(amplitudes * cos(...))`` over K = N/2 harmonics per
  sample) on the same length;
* 10⁶ steps of the transducer model (13 states: 4 mechanical, the coil current, 8 of the ISO
  2631 Wk filter) in under 1 s.

Issue 10 adds the half car (no target; for scale): 10⁶ steps of the zuo2013-half-car with the
transducer at both corners (26 states: 6 mechanical, 2 currents, 16 of the Wk filters at the
CG and the driver's seat), white road velocity with the rear input delayed by a whole number
of steps, and the profile with the rear wheel a + b behind (``--half-car`` runs only this).

``roadprofile`` on 10 km would take about an hour (N·K = 5·10¹¹), so it is timed on shorter
lengths at the same spacing and extrapolated with the exponent fitted to those timings
(2 for O(N·K) with K ∝ N); regenopt is timed on the same short lengths too, for a
like-for-like ratio. Without ``roadprofile`` installed (``pip install roadprofile``, optional
extra ``bench``), the same loop is timed as a clearly labelled in-script baseline.

Every timing is the best of ``--repeat`` runs (wall clock, :func:`time.perf_counter`); the
machine's load average is printed because other processes slow every number down.

Run: ``python -m studies.benchmarks.timedomain`` (add ``--quick`` for a smoke run).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Callable, Sequence

import numpy as np
import scipy.signal

import regenopt as ro
from regenopt.profile import synthesize_profile
from regenopt.simulate import discretise, simulate_profile, simulate_road, simulate_white


def best_of(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def harmonic_superposition_baseline(Gdn0: float, L: float, dx: float, seed: int) -> np.ndarray:
    """In-script O(N·K) baseline: the loop of ``roadprofile.RoadProfile.generate`` (v1.0.4)."""
    n_min, n_max, n0, w = 0.0078, 4.0, 0.1, 2
    x = np.arange(0, L + dx / 2.0, dx)
    components = int(L / dx / 2)
    ns = np.linspace(n_min, n_max, components)
    amp = np.sqrt(Gdn0 * (ns / n0) ** (-w) * 2 * (n_max - n_min) / components)
    phase = np.random.default_rng(seed).random(components) * 2 * np.pi
    profile = np.zeros(len(x))
    for i in range(len(x)):
        profile[i] = np.sum(amp * np.cos(2 * np.pi * ns * x[i] - phase))
    return profile


def roadprofile_generator() -> tuple[str, Callable[[float, float], object]]:
    try:
        import roadprofile
    except ImportError:
        return ("in-script copy of the roadprofile loop (package not installed)",
                lambda L, dx: harmonic_superposition_baseline(256e-6, L, dx, 0))
    rp = roadprofile.RoadProfile(Gdn0=256e-6)
    return (f"roadprofile {roadprofile.__version__} RoadProfile.generate (PyPI)",
            lambda L, dx: rp.generate(L=L, dx=dx))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.timedomain",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="timings per measurement (best)")
    parser.add_argument("--quick", action="store_true", help="small sizes (smoke run)")
    parser.add_argument("--half-car", action="store_true", help="only the half-car timings")
    parser.add_argument("--update", metavar="FILE.md",
                        help="with --half-car: write the section '## Time domain: half car' "
                             "of this Markdown file (regenopt.io.replace_markdown_section)")
    args = parser.parse_args(argv)
    if args.half_car:
        head = (f"# time-domain benchmark (half car): python {platform.python_version()}, numpy "
                f"{np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} cores, load "
                f"average {os.getloadavg()[0]:.2f} at start; best of {args.repeat}")
        print(head)
        lines = [head] + half_car(100_000 if args.quick else 1_000_000, args.repeat)
        print(f"load average at end {os.getloadavg()[0]:.2f}", file=sys.stderr)
        if args.update:
            from regenopt.io import replace_markdown_section

            replace_markdown_section(args.update, half_car_section(lines, args))
            print(f"updated {args.update}", file=sys.stderr)
        return 0
    road = ro.Road.iso8608_class("C")
    dx = 0.01
    length = 1000.0 if args.quick else 10_000.0
    steps = 100_000 if args.quick else 1_000_000
    baseline_lengths = (5.0, 10.0, 20.0) if args.quick else (40.0, 80.0, 160.0, 320.0)

    print(f"# time-domain benchmark: python {platform.python_version()}, numpy "
          f"{np.__version__}, scipy {scipy.__version__}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.2f} at start; best of {args.repeat}")

    # 1. road synthesis --------------------------------------------------------------------
    n = int(round(length / dx))
    t_ours = best_of(lambda: synthesize_profile(road, length=length, spacing=dx, seed=1),
                     args.repeat)
    print(f"regenopt synthesize_profile: {length / 1000:g} km at {dx * 100:g} cm "
          f"({n:.3g} samples): {t_ours:.3f} s")
    label, baseline = roadprofile_generator()
    print(f"baseline: {label}")
    rows = []
    for L in baseline_lengths:
        tb = best_of(lambda: baseline(L, dx), max(1, min(args.repeat, 3)))
        to = best_of(lambda: synthesize_profile(road, length=L, spacing=dx, seed=1),
                     args.repeat)
        rows.append((L, tb, to))
        print(f"  {L:7g} m ({int(L / dx):6d} samples): baseline {tb:8.3f} s, regenopt "
              f"{to * 1e3:7.3f} ms, ratio {tb / to:9.0f}x")
    Ls = np.log([r[0] for r in rows])
    slope = float(np.polyfit(Ls, np.log([r[1] for r in rows]), 1)[0])
    L_last, t_last = rows[-1][0], rows[-1][1]
    t_extra = t_last * (length / L_last) ** slope
    print(f"  fitted exponent of the baseline: {slope:.2f} (2 expected for O(N K), K = N/2)")
    print(f"  extrapolated baseline at {length / 1000:g} km: {t_extra:.3g} s "
          f"({t_extra / 3600:.2g} h) -> speed-up {t_extra / t_ours:.3g}x "
          f"(measured at {L_last:g} m: {rows[-1][1] / rows[-1][2]:.3g}x)")
    ok = t_ours < 1.0 and t_extra / t_ours >= 100
    print(f"  target (< 1 s and >= 100x): {'met' if ok else 'NOT met'}")

    # 2. simulation ------------------------------------------------------------------------
    car = ro.get_vehicle("zuo2013-midsize")
    transducer = ro.TRANSDUCER_PRESETS["ref-ballscrew"].with_load(2.0)
    system = ro.build_model(car, transducer, road, 20.0)
    n_states = len(system.states)
    fs = 1000.0
    t_white = best_of(lambda: simulate_white(system, duration=steps / fs, fs=fs, seed=1),
                      args.repeat)
    print(f"\nregenopt simulate_white: transducer model ({n_states} states), {steps:.3g} steps: "
          f"{t_white:.3f} s ({steps / t_white / 1e6:.2f} M steps/s); target < 1 s: "
          f"{'met' if t_white < 1.0 and steps >= 1_000_000 else 'n/a or NOT met'}")
    prof = synthesize_profile(road, length=steps * 0.02, spacing=0.02, seed=2).track(0)
    t_prof = best_of(lambda: simulate_profile(system, prof, fs=fs), args.repeat)
    print(f"regenopt simulate_profile (first-order hold): {steps:.3g} steps: {t_prof:.3f} s")
    # baselines for the recursion: a plain Python loop and scipy.signal.dlsim
    d = discretise(system, 1.0 / fs)
    k_loop = 20_000
    noise = np.random.default_rng(0).standard_normal((k_loop, n_states)) * 1e-3

    def loop() -> None:
        x = np.zeros(n_states)
        out = np.empty((k_loop, n_states))
        for k in range(k_loop):
            out[k] = x
            x = d.Phi @ x + noise[k]

    t_loop = best_of(loop, 2) * steps / k_loop
    dl = (d.Phi, np.eye(n_states), np.eye(n_states), np.zeros((n_states, n_states)), 1.0 / fs)
    t_dlsim = best_of(lambda: scipy.signal.dlsim(dl, noise), 2) * steps / k_loop
    print(f"  for scale: Python loop x = Phi x + w: {t_loop:.2f} s, scipy.signal.dlsim: "
          f"{t_dlsim:.2f} s per {steps:.3g} steps (timed on {k_loop} steps, scaled linearly)")
    print()
    half_car(steps, args.repeat)
    print(f"load average at end {os.getloadavg()[0]:.2f}", file=sys.stderr)
    return 0


def half_car_section(lines: list[str], args: argparse.Namespace) -> str:
    """The Markdown section of the half-car timings."""
    command = "python -m studies.benchmarks.timedomain --half-car" + (
        " --quick" if args.quick else "") + f" --repeat {args.repeat}"
    return "\n".join([
        "## Time domain: half car",
        "",
        f"Command: `{command} --update docs/benchmarks.md` (script, not a test). Issue 10 sets "
        "no target here; for scale against the quarter car's 10⁶ steps above. The half car "
        "(zuo2013-half-car, ref-ballscrew transducer with R_e = 2 Ohm at both corners, ISO 2631 "
        "Wk at the CG and the driver's seat) has two noise channels, the rear the front's "
        "source delayed by τ = 2.7 m / 20 m/s = 0.135 s, 135 steps at 1000 Hz. White input: "
        "the joint increment of both channels is drawn per step and the rear's enters 135 "
        "steps later (exact); the fixed cost is the joint Van Loan exponential (2·26·2 = 104 "
        "square) and the coupling of the initial state to the 135 pending steps. Profile: "
        "the periodic run solves for its periodic initial state first (two passes over the "
        "record). Output of the run recorded here:",
        "",
        "```",
        *lines,
        "```",
        "",
    ])


def half_car(steps: int, repeat: int) -> list[str]:
    """Timings of the half car (two noise channels, the wheelbase delay); the printed lines."""
    road = ro.Road.iso8608_class("C")
    car = ro.get_vehicle("zuo2013-half-car")
    transducer = ro.TRANSDUCER_PRESETS["ref-ballscrew"].with_load(2.0)
    speed = 20.0
    system = ro.build_model(car, transducer, road, speed)
    tau = float(system.noise.delays[-1])
    fs = 135 / tau                                # 1000 Hz: tau = 0.135 s is 135 steps
    t_white = best_of(lambda: simulate_white(system, duration=steps / fs, fs=fs, seed=1), repeat)
    out = [f"regenopt simulate_white: half car, transducer at both corners "
           f"({len(system.states)} states), rear input delayed by 135 steps, {steps:.3g} "
           f"steps: {t_white:.3f} s ({steps / t_white / 1e6:.2f} M steps/s)"]
    print(out[-1])
    spacing = speed / fs
    prof = synthesize_profile(road, length=steps * spacing, spacing=spacing, seed=2)
    t_prof = best_of(lambda: simulate_road(system, prof), repeat)
    out.append(f"regenopt simulate_road: half car, rear wheel a + b = 2.7 m behind, "
               f"{steps:.3g} steps (periodic run: two passes): {t_prof:.3f} s")
    print(out[-1])
    return out


if __name__ == "__main__":
    raise SystemExit(main())
