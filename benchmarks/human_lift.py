"""The box lift (sagittal human on its feet, 10 kg box, with and without a 15 kg sprung backpack): solve times.

The public call ``predict_lift`` (squat and stoop starts, Hermite–Simpson 20,
simultaneous coupling, structured exact derivatives, the NLP built once, IPOPT's
adaptive barrier, the stoop start in a forked child while this process solves
the squat start) is timed against peers measured in the same run,
interleaved:

* ``serial``: the same call with ``parallel=False`` (one start after the other);
* ``before``: what the call did before: ``predict`` from each start, one after
  the other, each building its own NLP, with IPOPT's default (monotone) barrier.

Times: wall, and CPU of this process plus its reaped children
(``resource.getrusage``: the forked start's CPU counts), three rounds, the
best kept; the load average is printed (the machine is shared: on a loaded
machine two processes of one session share its CPU slice, so the wall time
of the parallel call gains little there; CPU time is the comparable figure).
Then the whole CLI process, ``equipoise predict human-lift``, once per
equipment: wall and CPU (the run folder's figures are most of it).
The same lift solved by OpenSim Moco (with the ``opensim`` extra, in a
subprocess) is ``benchmarks/human_lift_moco.py``.  Run:
``python benchmarks/human_lift.py``.
"""

import os
import resource
import subprocess
import sys
import tempfile
import time

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.human_tasks import box_lift_problem, lift_system, predict_lift, strategy_guess, strategy_of
from equipoise.prediction.solve import SolverOptions, predict

ROUNDS = 3


def cpu() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed(fn):
    c, w = cpu(), time.perf_counter()
    out = fn()
    return out, cpu() - c, time.perf_counter() - w


def before(problem):
    """The call as it was: a ``predict`` per start, each with its own NLP build, IPOPT's monotone barrier."""
    return {s: predict(problem, transcription=HermiteSimpson(20), guess=strategy_guess(problem, s),
                       solver=SolverOptions()) for s in ("squat", "stoop")}


print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
for equipment in ("none", "backpack"):
    problem = box_lift_problem(lift_system(equipment=equipment))
    nc = problem.system.nq
    print(f"\nequipment {equipment}: {problem.system.primary.nq} body DOF + {nc - problem.system.primary.nq} "
          f"equipment DOF, Hermite-Simpson 20")
    calls = {"predict_lift": lambda: predict_lift(problem),
             "serial": lambda: predict_lift(problem, parallel=False),
             "before": lambda: before(problem)}
    best = {k: (float("inf"), float("inf")) for k in calls}
    for r in range(ROUNDS):
        line = []
        for k, fn in calls.items():
            out, c, w = timed(fn)
            best[k] = (min(best[k][0], c), min(best[k][1], w))
            line.append(f"{k} {c:.2f} s CPU {w:.2f} s wall")
            if k == "predict_lift":
                sols = out
            elif k == "before":
                old = out
        print(f"  round {r + 1} (load {os.getloadavg()[0]:.1f}): " + " | ".join(line))
    for k, res in sols.results.items():
        print(f"  start {k}: objective {res.objective:.6g}, posture {strategy_of(res.trajectory)}, "
              f"{res.iterations} iterations (before: {old[k].objective:.6g}, {old[k].iterations} iterations)")
    print(f"  kept: {sols.best}; best of {ROUNDS}: " + "; ".join(f"{k} {c:.2f} s CPU {w:.2f} s wall"
                                                             for k, (c, w) in best.items()) + " (goal: < 5 s)")

print("\nthe whole CLI process (import, solve, run folder with its figures):")
with tempfile.TemporaryDirectory() as tmp:
    for equipment in ("none", "backpack"):
        cmd = [sys.executable, "-m", "equipoise", "predict", "human-lift", "--equipment", equipment,
               "--out", os.path.join(tmp, equipment)]
        c0, w0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        print(f"  equipoise predict human-lift --equipment {equipment}: {time.perf_counter() - w0:.2f} s wall, "
              f"{c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime:.2f} s CPU (load {os.getloadavg()[0]:.1f})")
