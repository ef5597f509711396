"""Fixed-step implicit, ECCO and multirate co-simulation at equal accuracy (1e-6 over 3 s), side by side.

Cases: the thesis's three (two-link-smd), the thesis's arm with a 1e5 N/m item, and the two-mass
oscillator.  For each case, each stepping is set to the cheapest setting on its ladder that keeps the max error
(rad and m, every coordinate) within the target against the reference (CVODES, rtol 1e-12, sampled
every 0.1 ms, so its interpolation onto a run's macro steps is far below the target):

* fixed: ``implicit`` (implicit3-c1), the largest macro step H = 3 s / n on a 2^(1/4) ladder of n;
* ECCO: ``implicit`` with the energy step control (both scales, ``peak`` and the paper's ``step``), the loosest rtol on a 10^(1/4) ladder (atol 1e-12 J,
  first step 0.1 ms (its first p steps are the startup block's, at that step), reported at its macro steps);
* multirate: ``implicit`` with the item's RK4 sub-stepped k = 2, 4, 8 times, the largest H.

The peer, measured in the same run: the monolithic ``simulate(method="rk4")`` at its largest step meeting the same
target.  Then the chosen runs are timed interleaved (the public ``cosimulate`` call on a built partition, so no
compilation is timed; median of --repeats), CPU and wall, with the load printed.
Run: PYTHONPATH=src python benchmarks/bench_adaptive.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from equipoise import simulate
from equipoise.cases import get_case
from equipoise.cases.oscillator import two_mass_oscillator
from equipoise.coupling import CouplingError, Partition, SubsystemMethod, cosimulate
from equipoise.coupling.ecco import ECCO
from equipoise.errors import NonFiniteStateError
from equipoise.results.compare import compare
from equipoise.studies.cosim import smd_variant

TARGET, T_END = 1e-6, 3.0


def cases(quick: bool):
    out = []
    for v in (("horizontal",) if quick else ("vertical", "intermediate", "horizontal")):
        c = get_case("two-link-smd", v)
        out.append((f"two-link-smd {v}", c.system, c.x0, ["theta1", "theta2", "smd.r"]))
    stiff = smd_variant(mass=0.2, k=1e5)  # the thesis's SMD on a 1e5 N/m spring, same damping ratio
    out.append(("two-link-smd intermediate, k = 1e5 N/m", stiff, stiff.initial_state([-np.pi / 4, 0.0]),
                ["theta1", "theta2", "smd.r"]))
    s, x0 = two_mass_oscillator()
    out.append(("two-mass oscillator", s, x0, ["x1", "m2.r"]))
    return out


def _trajectory(run):
    return getattr(run, "trajectory", run)  # a co-simulation's result, or the monolithic peer's Trajectory


def error(run, ref, names) -> float:
    return compare(_trajectory(run), ref, names).max_abs_error()


def ladder_monolithic(system, x0, ref, names, H_top):
    """The peer: the largest RK4 step of the monolithic ``simulate`` (T/n up the same ladder) meeting the target."""
    n = T_END / H_top
    for _ in range(32):
        H = T_END / round(n)
        try:
            if error(simulate(system, x0, t_end=T_END, dt=H, method="rk4"), ref, names) <= TARGET:
                return H
        except NonFiniteStateError:  # a step beyond RK4's stability limit (the stiff item)
            pass
        n *= 2 ** 0.25
    return None


def ladder_fixed(system, x0, ref, names, part, H_top):
    """The largest H = T/n (n from T/H_top up a 2^(1/4) ladder) meeting the target; None if none does."""
    n = T_END / H_top
    for _ in range(32):
        H = T_END / round(n)
        try:
            if error(cosimulate(system, x0, t_end=T_END, dt=H, partition=part), ref, names) <= TARGET:
                return H
        except CouplingError:
            pass
        n *= 2 ** 0.25
    return None


def ladder_ecco(system, x0, ref, names, part, scale):
    for k in range(8, 44):
        ctl = ECCO(rtol=10 ** (-k / 4), atol=1e-12, scale=scale)
        try:
            if error(cosimulate(system, x0, t_end=T_END, dt=1e-4, partition=part, step_control=ctl),
                     ref, names) <= TARGET:
                return ctl
        except CouplingError:
            pass
    return None


def timed(fn, repeats):
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return float(np.median(cpu)), float(np.median(wall))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="the horizontal thesis case, the stiff item and the "
                                                         "oscillator only")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    print(f"target {TARGET:g} over {T_END:g} s; load average {os.getloadavg()}")
    rows = []
    for label, system, x0, names in cases(a.quick):
        ref = simulate(system, x0, t_end=T_END, dt=1e-4, rtol=1e-12, atol=1e-14)
        configs = []
        Hm = ladder_monolithic(system, x0, ref, names, 1e-2)
        if Hm:
            configs.append(("monolithic simulate(rk4) (peer)", f"dt = {Hm:.3g} s", lambda H=Hm: simulate(
                system, x0, t_end=T_END, dt=H, method="rk4")))
        part = Partition(system)
        H = ladder_fixed(system, x0, ref, names, part, 1e-2)
        if H:
            configs.append(("fixed implicit", f"H = {H:.3g} s", lambda H=H, p=part: cosimulate(
                system, x0, t_end=T_END, dt=H, partition=p)))
        ppart = Partition(system, power=True)
        for scale in ("peak", "step"):
            ctl = ladder_ecco(system, x0, ref, names, ppart, scale)
            if ctl:
                configs.append((f"ECCO implicit ({scale})", f"rtol = {ctl.rtol:.2g}", lambda c=ctl, p=ppart:
                                cosimulate(system, x0, t_end=T_END, dt=1e-4, partition=p, step_control=c)))
        for k in (2, 4, 8):
            mpart = Partition(system, equipment=SubsystemMethod(substeps=k))
            Hk = ladder_fixed(system, x0, ref, names, mpart, 2e-2)
            if Hk:
                configs.append((f"multirate k={k}", f"H = {Hk:.3g} s", lambda H=Hk, p=mpart: cosimulate(
                    system, x0, t_end=T_END, dt=H, partition=p)))
        results = {name: [] for name, _, _ in configs}
        for name, _, fn in configs:
            fn()  # warm: builds and compiles outside the timing
        for _ in range(a.repeats):  # interleaved
            for name, _, fn in configs:
                results[name].append(timed(fn, 1))
        for name, setting, fn in configs:
            run = fn()
            cpu = float(np.median([r[0] for r in results[name]]))
            wall = float(np.median([r[1] for r in results[name]]))
            steps = len(run.steps) - 1 if hasattr(run, "steps") else len(run) - 1
            rows.append((label, name, setting, steps, error(run, ref, names), cpu, wall,
                         _trajectory(run).meta["solver"].get("wall_time_s", float("nan"))))
        if not configs:
            rows.append((label, "none", "-", 0, float("nan"), 0, 0, 0))
    print(f"load average after {os.getloadavg()}")
    head = ("case", "stepping", "setting", "macro steps", "max error", "CPU ms", "wall ms", "loop ms (last run)")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.2g} | {1e3 * r[5]:.1f} | {1e3 * r[6]:.1f} | "
              f"{1e3 * r[7]:.1f} |")


if __name__ == "__main__":
    main()
