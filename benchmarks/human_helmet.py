"""The helmet head turn (3D de Leva body rooted at the pelvis, 26 DOF; example-robot-data's human.urdf,
36 DOF, where the humans extra is installed): solve times with each equipment.

The public call ``predict`` on ``head_turn_problem`` (Hermite–Simpson 15, no
exploration, structured exact derivatives) against the same NLP with
CasADi's automatic derivatives, interleaved, three rounds, best kept; CPU
time of this process and wall time; the load average is printed (the
machine is shared).  Run: ``python benchmarks/human_helmet.py``.
"""

import os
import time

import numpy as np

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.human_tasks import HELMET_INTERVALS, NECK, head_turn_problem, helmet_system
from equipoise.scenario.importer import shipped_human_urdf
from equipoise.prediction.solve import SolverOptions, predict


def timed(fn):
    c, w = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - w


print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
tr = HermiteSimpson(HELMET_INTERVALS)
bodies = ["de-leva"] + (["human-urdf"] if shipped_human_urdf() is not None else [])
if len(bodies) == 1:
    print("human.urdf: skipped (install the humans extra: example-robot-data)")
for body in bodies:
    for equipment in ("none", "helmet", "helmet-device"):
        problem = head_turn_problem(helmet_system(equipment=equipment, body=body))
        m, n = problem.system.primary.nq, problem.system.nq
        best = [np.inf, np.inf]
        for r in range(3):
            res, c1, w1 = timed(lambda: predict(problem, transcription=tr, explore=None))
            peer, c2, w2 = timed(lambda: predict(problem, transcription=tr, explore=None,
                                                 solver=SolverOptions(structured=False)))
            best = [min(best[0], c1), min(best[1], c2)]
        neck = {c: float(np.max(np.abs(res.trajectory[f"tau_{c}"]))) for c in NECK[body]}
        print(f"{body} {equipment}: {m} body + {n - m} equipment DOF; predict {best[0]:.2f} s CPU (last wall "
              f"{w1:.2f} s, build {res.build_time_s:.2f} s), automatic derivatives {best[1]:.2f} s CPU; objective "
              f"{res.objective:.6g} ({res.iterations} iterations); peak neck "
              + ", ".join(f"{k} {v:.2f}" for k, v in neck.items()) + f" N·m (goal: < 60 s; load "
              f"{os.getloadavg()[0]:.1f})", flush=True)
