"""One walking step at 1.2 m/s (two-legged sagittal body on a floating pelvis, 14 DOF), with and without a
20 kg backpack: solve times.

The public call ``predict_step`` on ``step_problem`` (Hermite–Simpson with interpolated midpoint controls,
``STEP_INTERVALS`` intervals, from ``step_guess``, structured exact derivatives) against plain
Hermite–Simpson (midpoint controls free: the contact forces then alternate between nodes and midpoints, the
pattern the interpolation removes), interleaved, two rounds, best kept; CPU time of this process and wall
time; the load average is printed (the machine is shared).  (CasADi's automatic derivatives, the other
peer of the lift and helmet benchmarks, do not converge on this problem within IPOPT's 1000 iterations.)
Run: ``python benchmarks/human_step.py``.
"""

import os
import time

import numpy as np

from equipoise.prediction import walk_task as W
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.solve import predict


def timed(fn):
    c, w = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - w


print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared); {W.STEP_INTERVALS} intervals, "
      f"{W.SPEED_M_S} m/s, step {W.STEP_S} s")
for equipment in ("none", "backpack"):
    problem = W.step_problem(W.step_system(equipment=equipment))
    m, n = problem.system.primary.nq, problem.system.nq
    best = [np.inf, np.inf]
    for r in range(2):
        res, c1, w1 = timed(lambda: W.predict_step(problem))
        peer, c2, w2 = timed(lambda: predict(problem, transcription=HermiteSimpson(W.STEP_INTERVALS),
                                             guess=W.step_guess(problem), explore=None))
        best = [min(best[0], c1), min(best[1], c2)]
    tr = res.trajectory
    peaks = {c: float(np.max(np.abs(tr[f"tau_{c}"]))) for c in ("hip_r", "knee_r", "ankle_r", "lumbar")}
    print(f"{equipment}: {m} body + {n - m} equipment DOF; predict_step {best[0]:.2f} s CPU "
          f"(last wall {w1:.2f} s), "
          f"free midpoints {best[1]:.2f} s CPU (objective {peer.objective:.6g}); {res.status}, "
          f"objective {res.objective:.6g} (effort {res.objective_terms['effort']:.6g}, "
          f"{res.iterations} iterations); "
          "peak stance " + ", ".join(f"{k} {v:.1f}" for k, v in peaks.items()) + " N·m (goal: < 60 s)")
