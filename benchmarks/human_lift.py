"""The box lift (sagittal human on its feet, 10 kg box, with and without a 15 kg sprung backpack): solve times.

The public call ``predict_lift`` (squat and stoop starts, Hermite–Simpson 20,
simultaneous coupling, structured exact derivatives) is timed against a peer
measured in the same run, interleaved: the same NLP with CasADi's own
automatic derivatives (``SolverOptions(structured=False)``), from the squat
start alone (one solve; the public call makes two).  Times are CPU time of
this process (``time.process_time``) and wall time, three rounds, the best
kept; the load average is printed (the machine is shared).  The squat and
stoop minima found are printed with their objectives.  The same lift solved by
OpenSim Moco (with the ``opensim`` extra) is ``benchmarks/human_lift_moco.py``.
Run: ``python benchmarks/human_lift.py``.
"""

import os
import time

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.human_tasks import box_lift_problem, lift_system, predict_lift, strategy_guess, strategy_of
from equipoise.prediction.solve import SolverOptions, predict

ROUNDS = 3


def timed(fn):
    c, w = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - w


print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
for equipment in ("none", "backpack"):
    problem = box_lift_problem(lift_system(equipment=equipment))
    nc = problem.system.nq
    print(f"\nequipment {equipment}: {problem.system.primary.nq} body DOF + {nc - problem.system.primary.nq} "
          f"equipment DOF, Hermite-Simpson 20")
    best = {"public": (float("inf"),) * 2, "peer": (float("inf"),) * 2}
    for r in range(ROUNDS):
        sols, c1, w1 = timed(lambda: predict_lift(problem, transcription=HermiteSimpson(20)))
        peer, c2, w2 = timed(lambda: predict(problem, transcription=HermiteSimpson(20),
                                             guess=strategy_guess(problem, "squat"),
                                             solver=SolverOptions(structured=False)))
        best["public"] = min(best["public"], (c1, w1))
        best["peer"] = min(best["peer"], (c2, w2))
        print(f"  round {r + 1}: predict_lift (2 starts) {c1:.2f} s CPU {w1:.2f} s wall | "
              f"automatic derivatives (1 start) {c2:.2f} s CPU {w2:.2f} s wall")
    for k, res in sols.results.items():
        print(f"  start {k}: objective {res.objective:.6g}, posture {strategy_of(res.trajectory)}, "
              f"{res.iterations} iterations")
    print(f"  peer objective {peer.objective:.6g}")
    print(f"  best: predict_lift {best['public'][0]:.2f} s CPU; peer {best['peer'][0]:.2f} s CPU "
          f"(goal: < 5 s per lift)")
