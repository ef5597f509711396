"""Benchmark 2: a whole simulation of the thesis model, equipoise vs ``mujoco.rollout``.

The thesis model (two links + SMD, intermediate start) over 3 s, RK4 at
dt = 1e-4 (30,000 steps) on both sides:

* equipoise states only: one generated C loop over the compiled RK4 step of
  the monolithic ``ode`` (:func:`equipoise.codegen.fastrun.make_run`), the same
  work ``mujoco.rollout`` does (states at every step);
* equipoise ``simulate(..., method="rk4")``: the user-facing call, which
  also integrates the energy quadratures and computes every output column
  (accelerations, wrenches, energy balance) over the 30,001 samples;
* MuJoCo: ``mujoco.rollout.rollout`` of the same model, ``integrator=RK4``,
  ``timestep=1e-4``, contacts and constraints disabled, energy off, output
  buffer preallocated; for context, ``mj_step`` in a plain C loop
  (:mod:`equipoise.bench.mujoco_loop`), the least MuJoCo can spend.

Accuracy: each final state against the adaptive reference
(``method="reference"``, CVODES at rtol = atol = 1e-12), and the two against
each other.  Target: ≥ 15× faster than ``mujoco.rollout`` at equal or better
final-state accuracy.  Times are medians of this process's CPU time over
rounds in which all runs alternate (robust to other work on a shared machine).
"""

from __future__ import annotations

import time

import numpy as np

from equipoise.cases import get_case
from equipoise.codegen.fastrun import make_run
from equipoise.integrate.steppers import rk_step_function
from equipoise.system.monolithic import SystemFunctions
from equipoise.simulation.run import simulate
from equipoise.bench.common import BenchTable, median_times
from equipoise.bench.mujoco_loop import mj_step_loop
from equipoise.bench.mujoco_model import benchmark_model

TARGET_RATIO = 15.0
T_END, DT = 3.0, 1e-4
REPEATS = 11
COLUMNS = ["run", "steps", "time [ms]", "µs/step", "speed-up vs mujoco.rollout", "final |Δx|∞ vs reference",
           "final |Δx|∞ vs MuJoCo", "target", "met"]


def run(*, quick: bool = False) -> BenchTable:
    """Benchmark 2 (``quick``: 0.1 s, one repeat)."""
    import mujoco
    from mujoco import rollout

    t_end = 0.1 if quick else T_END
    repeats = 1 if quick else REPEATS
    case = get_case("two-link-smd")
    system, x0 = case.system, case.x0
    n = int(round(t_end / DT))
    fns = SystemFunctions(system)
    tau = np.zeros(system.primary.nq)

    ref = simulate(system, x0, t_end=t_end, dt=t_end, method="reference", rtol=1e-12, atol=1e-12, functions=fns)
    x_ref = _final(ref, system)

    states_run = make_run(rk_step_function(fns.ode))
    x_eq = states_run(x0, tau, DT, n)[:, -1]
    sim = simulate(system, x0, t_end=t_end, dt=DT, method="rk4", functions=fns)  # compiles once
    x_sim = _final(sim, system)

    mj = benchmark_model(system.model, timestep=DT)
    data = mujoco.MjData(mj.model)
    state0 = mj.initial_state(data, x0)
    out = np.empty((1, n, state0.size))
    rollout.rollout(mj.model, data, state0[None], nstep=n, state=out)
    x_mj = mj.state_from_full(out[0, -1])
    loop = _mj_step_loop(mj, data, state0, n)
    x_loop = loop() if loop is not None else None

    timed = [lambda: states_run(x0, tau, DT, n),
             lambda: simulate(system, x0, t_end=t_end, dt=DT, method="rk4", functions=fns),
             lambda: rollout.rollout(mj.model, data, state0[None], nstep=n, state=out)]
    if loop is not None:
        timed.append(loop)
    t_states, t_sim, t_mj, *rest = median_times(*timed, repeats=repeats, clock=time.process_time)
    t_loop = rest[0] if rest else None

    runs = {"eq": x_eq, "sim": x_sim, "mj": x_mj, "loop": x_loop}
    err = {k: float(np.max(np.abs(x - x_ref))) for k, x in runs.items() if x is not None}
    dmj = {k: float(np.max(np.abs(x - x_mj))) for k, x in runs.items() if x is not None}
    table = BenchTable(f"2. whole run: thesis model, {t_end:g} s, RK4 dt={DT:g} ({n} steps)", COLUMNS)
    ratio = t_mj / t_states
    accurate = err["eq"] <= err["mj"] * (1 + 1e-6) + 1e-13
    table.add("equipoise states (C loop)", n, t_states * 1e3, t_states / n * 1e6, ratio, err["eq"], dmj["eq"],
              f"≥ {TARGET_RATIO:g}×, error ≤ MuJoCo's", "yes" if ratio >= TARGET_RATIO and accurate else "no")
    table.add("equipoise simulate(rk4), all outputs", n, t_sim * 1e3, t_sim / n * 1e6, t_mj / t_sim, err["sim"],
              dmj["sim"], "—", "—")
    table.add("mujoco.rollout (RK4)", n, t_mj * 1e3, t_mj / n * 1e6, 1.0, err["mj"], dmj["mj"], "—", "—")
    if t_loop is not None:
        table.add("MuJoCo mj_step in a C loop (stores nothing)", n, t_loop * 1e3, t_loop / n * 1e6, t_mj / t_loop,
                  err["loop"], dmj["loop"], "—", "—")
    table.notes.append(f"reference: CVODES rtol = atol = 1e-12 ({ref.meta['solver']['steps']} steps); "
                       "|Δx|∞ over [q; v] at t_end")
    table.notes.append(f"simulate adds the energy quadratures and, over {n + 1} samples, accelerations, wrenches "
                       f"and the energy balance (each one generated C loop): {t_sim / t_states:.2f}× the states-only run")
    table.notes.append(f"MuJoCo {mujoco.__version__}: {mj.note}")
    table.notes.append(f"times: medians of CPU time over {repeats} interleaved rounds")
    return table


def _mj_step_loop(mj, data, state0, n: int):
    """``run() -> x_final``: ``n`` ``mj_step`` calls in a C loop from ``state0`` (``None`` if unavailable)."""
    import mujoco

    steps = mj_step_loop()
    if steps is None:
        return None
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS

    def run() -> np.ndarray:
        mujoco.mj_setState(mj.model, data, state0, spec)
        steps(mj.model, data, n)
        return mj.state_from_data(data)

    return run


def _final(traj, system) -> np.ndarray:
    names = system.coordinate_names
    return np.array([traj.columns[c][-1] for c in names] + [traj.columns[c + "_dot"][-1] for c in names])
