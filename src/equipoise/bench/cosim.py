"""Benchmark 3: co-simulation cost per macro step, each scheme relative to a monolithic step.

Target: ≤ 1.5× a monolithic step.  Both sides run the thesis model
(two-link + SMD, intermediate start) for 3,000 steps of 1 ms through the same
machinery, measured in the same process: the monolithic RK4 step of the
assembled system and each scheme's macro step, each as one generated C loop
(:mod:`equipoise.codegen.fastrun`; the CasADi VM without a compiler).  The whole
``cosimulate`` call (start-up block, checks and outputs included) is shown
beside the loop, as CPU-time medians over interleaved rounds with the
whole ``simulate(method="rk4")`` call at the same step (the user-facing peer),
both as docs/cosimulation.md calls it (no ``partition=``: the partition kept per
system is reused) and with a ``partition=`` passed; and every run's error
against the reference, so that a cheap wrong scheme cannot look good.  Loop
times are CPU-time medians of rounds interleaved with the monolithic loop (one
process, one thread).
"""

from __future__ import annotations

import os
import time

import numpy as np

from equipoise.cases import get_case
from equipoise.coupling import Partition, cosimulate, initial_exchange
from equipoise.coupling.errors import CouplingError
from equipoise.coupling.master import _loop
from equipoise.coupling.labels import parse_scheme
from equipoise.codegen.fastrun import make_run
from equipoise.integrate.steppers import rk_step_function
from equipoise.system.monolithic import SystemFunctions
from equipoise.simulation.run import _augmented, simulate
from equipoise.bench.common import BenchTable, median_times

TARGET_RATIO = 1.5
WHOLE_TARGET = 2.0  # the whole cosimulate call against the whole simulate(rk4) call, either way it is called
SCHEMES = ("zoh-jacobi", "zoh-gauss-seidel", "extrapolate2", "iterate3-aitken", "implicit3-c0", "implicit3-c1")


def run(*, quick: bool = False) -> BenchTable:
    steps = 300 if quick else 3000
    H = 1e-3
    repeats = 3 if quick else 21
    c = get_case("two-link-smd", "intermediate")
    fns = SystemFunctions(c.system)
    # the monolithic step as simulate() runs it: the ODE with its two energy quadratures, as the
    # co-simulation's macro step carries its own energy quadratures and diagnostics
    mono = make_run(rk_step_function(_augmented(fns)))
    xa0 = np.r_[c.x0, 0.0, 0.0]
    def mono_loop():
        return mono(xa0, np.zeros(2), H, steps)

    t_mono = median_times(mono_loop, repeats=repeats, clock=time.process_time)[0] / steps
    ref = simulate(c.system, c.x0, t_end=steps * H, dt=H, rtol=1e-12, atol=1e-14)
    part = Partition(c.system)
    table = BenchTable(f"3. co-simulation cost per macro step (two-link + SMD, H = 1 ms, {steps} steps)",
                       ["scheme", "loop µs/step", "ratio to monolithic", "whole call ms (CPU)",
                        "whole call, partition= ms (CPU)", "ratio to simulate(rk4)", "ratio, partition=",
                        "max |Δθ| [rad]", "≤ 1.5×", "whole call ≤ 2×"])
    load0 = os.getloadavg()[0]

    def mono_call():
        return simulate(c.system, c.x0, t_end=steps * H, dt=H, method="rk4")

    t_sim = median_times(mono_call, repeats=repeats, clock=time.process_time)[0]
    table.add("monolithic RK4 (+ energy quadratures)", t_mono * 1e6, 1.0, t_sim * 1e3, float("nan"), 1.0, 1.0, 0.0,
              "-", "-")
    for label in (SCHEMES[:2] + SCHEMES[-1:]) if quick else SCHEMES:
        scheme = parse_scheme(label)
        loop = _loop(part, scheme, None)
        z0 = np.zeros(loop.nx)
        z0[: loop.nx - 2] = scheme.initial_state(part, c.x0, *initial_exchange(part, c.x0, np.zeros(part.m)))
        try:
            t_mono_here, t_loop = (t / steps for t in median_times(
                mono_loop, lambda: loop(z0, np.zeros(loop.nu), H, steps), repeats=repeats, clock=time.process_time))
        except FloatingPointError:
            table.add(label, float("nan"), float("nan"), float("nan"), float("nan"), float("nan"), float("nan"),
                      "diverges", "-", "-")
            continue
        try:
            t_sim, t_call, t_part = median_times(
                mono_call,
                lambda: cosimulate(c.system, c.x0, t_end=steps * H, dt=H, scheme=parse_scheme(label)),
                lambda: cosimulate(c.system, c.x0, t_end=steps * H, dt=H, scheme=scheme, partition=part,
                                   functions=fns),
                repeats=repeats, clock=time.process_time)
            res = cosimulate(c.system, c.x0, t_end=steps * H, dt=H, scheme=scheme, partition=part, functions=fns)
            err = max(float(np.max(np.abs(res.trajectory[n] - ref[n]))) for n in ("theta1", "theta2"))
        except CouplingError as exc:  # a diverging scheme is reported, not timed as a solution; a bug raises
            t_call = t_part = t_sim = float("nan")
            err = type(exc).__name__
        ratio = t_loop / t_mono_here
        whole = max(t_call, t_part) / t_sim
        table.add(label, t_loop * 1e6, ratio, t_call * 1e3, t_part * 1e3, t_call / t_sim, t_part / t_sim, err,
                  "yes" if ratio <= TARGET_RATIO else "no", "yes" if whole <= WHOLE_TARGET else "no")
    table.notes.append(f"compiled loops: {mono.compiled}; the ratio compares loop bodies (one macro step vs one "
                       f"monolithic RK4 step): CPU-time medians of {repeats} rounds, each scheme's loop interleaved "
                       f"with the monolithic one (the first row: its own median); 'whole call' adds the start-up "
                       f"block, checks and output columns: CPU-time medians of {repeats} rounds interleaved with the "
                       f"whole simulate(rk4) call of the same horizon (the ratios: as docs/cosimulation.md calls it, "
                       f"and with partition= and functions= passed); load average {load0:.2f} before, "
                       f"{os.getloadavg()[0]:.2f} after")
    return table

