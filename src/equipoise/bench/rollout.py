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
final-state accuracy.

Then planar chains of N = 2, 8, 32, 128 uniform links (every joint 0.3 rad
from hanging, at rest), 1 s at dt = 1e-3: the whole ``simulate(rk4)`` call,
the states-only loop and ``mujoco.rollout``, each chain's three runs
alternating in every round.  Target: ``simulate`` ≥ 10× faster than
``mujoco.rollout`` at every N.  Agreement: the final states against MuJoCo's
(the same RK4 on the same ODE).

Times are medians of this process's CPU time and of wall time over rounds in
which all runs of a model alternate; the load average is in the notes.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from equipoise.cases import get_case
from equipoise.codegen.fastrun import make_run
from equipoise.integrate.steppers import rk_step_function
from equipoise.system.monolithic import SystemFunctions
from equipoise.simulation.run import simulate
from equipoise.bench.common import BenchTable
from equipoise.bench.mujoco_loop import mj_step_loop
from equipoise.bench.mujoco_model import benchmark_model
from equipoise.model.builders import planar_chain
from equipoise.system.assembly import assemble

TARGET_RATIO = 15.0
T_END, DT = 3.0, 1e-4
REPEATS = 11
CHAIN_SIZES, CHAIN_T_END, CHAIN_DT = (2, 8, 32, 128), 1.0, 1e-3
CHAIN_TARGET_RATIO = 10.0
COLUMNS = ["run", "steps", "time [ms]", "wall [ms]", "µs/step", "speed-up vs mujoco.rollout",
           "final |Δx|∞ vs reference", "final |Δx|∞ vs MuJoCo", "target", "met"]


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
    (t_states, w_states), (t_sim, w_sim), (t_mj, w_mj), *rest = interleaved_times(*timed, repeats=repeats)
    t_loop, w_loop = rest[0] if rest else (None, None)

    runs = {"eq": x_eq, "sim": x_sim, "mj": x_mj, "loop": x_loop}
    err = {k: float(np.max(np.abs(x - x_ref))) for k, x in runs.items() if x is not None}
    dmj = {k: float(np.max(np.abs(x - x_mj))) for k, x in runs.items() if x is not None}
    table = BenchTable(f"2. whole run: thesis model, {t_end:g} s, RK4 dt={DT:g} ({n} steps); "
                       f"N-link chains, {CHAIN_T_END if not quick else 0.1:g} s, dt={CHAIN_DT:g}", COLUMNS)
    ratio = t_mj / t_states
    accurate = err["eq"] <= err["mj"] * (1 + 1e-6) + 1e-13
    table.add("equipoise states (C loop)", n, t_states * 1e3, w_states * 1e3, t_states / n * 1e6, ratio, err["eq"],
              dmj["eq"], f"≥ {TARGET_RATIO:g}×, error ≤ MuJoCo's", "yes" if ratio >= TARGET_RATIO and accurate else "no")
    table.add("equipoise simulate(rk4), all outputs", n, t_sim * 1e3, w_sim * 1e3, t_sim / n * 1e6, t_mj / t_sim,
              err["sim"], dmj["sim"], "—", "—")
    table.add("mujoco.rollout (RK4)", n, t_mj * 1e3, w_mj * 1e3, t_mj / n * 1e6, 1.0, err["mj"], dmj["mj"], "—", "—")
    if t_loop is not None:
        table.add("MuJoCo mj_step in a C loop (stores nothing)", n, t_loop * 1e3, w_loop * 1e3, t_loop / n * 1e6,
                  t_mj / t_loop, err["loop"], dmj["loop"], "—", "—")
    for size in CHAIN_SIZES[:2] if quick else CHAIN_SIZES:
        _chain_rows(table, size, t_end=0.1 if quick else CHAIN_T_END, repeats=repeats)
    table.notes.append(f"reference: CVODES rtol = atol = 1e-12 ({ref.meta['solver']['steps']} steps); "
                       "|Δx|∞ over [q; v] at t_end")
    table.notes.append(f"simulate adds the energy quadratures and, over {n + 1} samples, accelerations, wrenches "
                       f"and the energy (the step's second output, one generated C loop): "
                       f"{t_sim / t_states:.2f}× the states-only run")
    table.notes.append("chains: every joint 0.3 rad from hanging, at rest; simulate's speed-up is the row's target")
    table.notes.append(f"MuJoCo {mujoco.__version__}: {mj.note}")
    table.notes.append(f"times: medians of CPU time (time [ms]) and of wall time over {repeats} rounds in which the "
                       f"runs of each model alternate; load average {os.getloadavg()[0]:.1f} at the end")
    return table


def interleaved_times(*fns, repeats: int) -> list[tuple[float, float]]:
    """``(median CPU time, median wall time)`` of each of ``fns`` in seconds, over rounds that run each once
    (after one warm-up round)."""
    for fn in fns:
        fn()
    cpu: list[list[float]] = [[] for _ in fns]
    wall: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, c, w in zip(fns, cpu, wall):
            c0, w0 = time.process_time(), time.perf_counter()
            fn()
            c.append(time.process_time() - c0)
            w.append(time.perf_counter() - w0)
    return [(statistics.median(c), statistics.median(w)) for c, w in zip(cpu, wall)]


def _chain_rows(table: BenchTable, size: int, *, t_end: float, repeats: int) -> None:
    """simulate(rk4), the states-only loop and mujoco.rollout on an N-link chain, interleaved."""
    import mujoco
    from mujoco import rollout

    system = assemble(planar_chain([1.0] * size, [1.0] * size, name=f"chain{size}"))
    x0 = np.zeros(system.nx)
    x0[:size] = 0.3
    n = int(round(t_end / CHAIN_DT))
    fns = SystemFunctions(system)
    tau = np.zeros(size)
    sim = simulate(system, x0, t_end=t_end, dt=CHAIN_DT, method="rk4", functions=fns)  # builds once
    states_run = make_run(rk_step_function(fns.ode))
    x_eq = states_run(x0, tau, CHAIN_DT, n)[:, -1]
    mj = benchmark_model(system.model, timestep=CHAIN_DT)
    data = mujoco.MjData(mj.model)
    state0 = mj.initial_state(data, x0)
    out = np.empty((1, n, state0.size))
    rollout.rollout(mj.model, data, state0[None], nstep=n, state=out)
    x_mj = mj.state_from_full(out[0, -1])
    (t_sim, w_sim), (t_st, w_st), (t_mj, w_mj) = interleaved_times(
        lambda: simulate(system, x0, t_end=t_end, dt=CHAIN_DT, method="rk4", functions=fns),
        lambda: states_run(x0, tau, CHAIN_DT, n),
        lambda: rollout.rollout(mj.model, data, state0[None], nstep=n, state=out), repeats=repeats)
    d_sim = float(np.max(np.abs(_final(sim, system) - x_mj)))
    d_st = float(np.max(np.abs(x_eq - x_mj)))
    ratio = t_mj / t_sim
    table.add(f"chain N={size}: equipoise simulate(rk4), all outputs", n, t_sim * 1e3, w_sim * 1e3,
              t_sim / n * 1e6, ratio, "—", d_sim, f"≥ {CHAIN_TARGET_RATIO:g}×",
              "yes" if ratio >= CHAIN_TARGET_RATIO else "no")
    table.add(f"chain N={size}: equipoise states (C loop)", n, t_st * 1e3, w_st * 1e3, t_st / n * 1e6, t_mj / t_st,
              "—", d_st, "—", "—")
    table.add(f"chain N={size}: mujoco.rollout (RK4)", n, t_mj * 1e3, w_mj * 1e3, t_mj / n * 1e6, 1.0, "—", 0.0,
              "—", "—")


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
