"""Benchmark 5: prediction solve times for each thesis case, transcription and coupling.

Target: the lift task (Hermite–Simpson, 100 intervals, with the SMD) solved
with the defaults (coarse exploration, then the best minimum refined) in
≤ 0.15 s of IPOPT; OpenSim Moco took 8.4 s for it on this machine in an
independent measurement (Moco cannot run in the same process as CasADi, so
it is quoted, not re-measured).  Times are wall-clock medians over repeats
of the whole ``predict`` call (build + solve) and of the solve alone
(``result.wall_time_s``: the exploration, IPOPT with its starts and coupling
iterations), not interleaved with a peer; every solve's status and
free-fall deviations are shown so a fast wrong answer cannot pass.  The
notes list the default lift's objective on every grid the command line
offers against the better basin's on that grid
(:func:`equipoise.studies.prediction.lift_grids`; quick: three grids).
"""

from __future__ import annotations

import statistics
import time

from equipoise.prediction import BSpline, HermiteSimpson, Simultaneous, Staggered, Trapezoidal, predict
from equipoise.prediction.tasks import deviations, lift_problem, thesis_free_fall
from equipoise.studies.prediction import LIFT_GRIDS, lift_grids
from equipoise.bench.common import BenchTable

LIFT_TARGET_S = 0.15
MOCO_LIFT_S = 8.4


def _timed(fn, repeats: int):
    walls, res = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        res = fn()
        walls.append(time.perf_counter() - t)
    return statistics.median(walls), res


def run(*, quick: bool = False) -> BenchTable:
    repeats = 1 if quick else 3
    table = BenchTable("5. prediction solve times (two-link + SMD)",
                       ["task", "transcription", "coupling", "status", "NLP iter", "solve [s]", "total [s]",
                        "max |θ−θref| [rad]", "max |τ| [N·m]"])
    transcriptions = {"hermite-simpson": lambda: HermiteSimpson(intervals=180),
                      "trapezoidal": lambda: Trapezoidal(intervals=180),
                      "bspline": lambda: BSpline(control_points=48, intervals=180)}
    couplings = {"simultaneous": Simultaneous, "staggered": lambda: Staggered(exchange="state", relaxation="aitken")}
    variants = ("horizontal",) if quick else ("vertical", "intermediate", "horizontal")
    for variant in variants:
        problem, ref = thesis_free_fall(variant)
        for tname, make_t in transcriptions.items():
            for cname, make_c in couplings.items():
                if quick and (tname, cname) != ("hermite-simpson", "simultaneous"):
                    continue
                total, res = _timed(lambda: predict(problem, transcription=make_t(), coupling=make_c()), repeats)
                dev = deviations(res.trajectory, ref)
                table.add(f"free fall ({variant})", tname, cname, res.status, res.iterations,
                          res.wall_time_s, total, dev["max_abs_theta_error_rad"], dev["max_abs_tau_Nm"])
    lift = lift_problem()
    total, res = _timed(lambda: predict(lift, transcription=HermiteSimpson(intervals=100)), repeats)
    table.add("lift", "hermite-simpson (100)", "simultaneous", res.status, res.iterations, res.wall_time_s,
              total, float("nan"), float(abs(res.trajectory["tau_theta1"]).max()))
    met = res.wall_time_s <= LIFT_TARGET_S
    table.notes.append(f"lift (HS-100, SMD): IPOPT {res.wall_time_s:.3f} s, whole call {total:.3f} s; "
                       f"target ≤ {LIFT_TARGET_S} s: {'met' if met else 'not met'}; "
                       f"J = {res.objective:.3f}; OpenSim Moco (quoted, measured separately on this machine): "
                       f"{MOCO_LIFT_S} s → "
                       f"{MOCO_LIFT_S / max(res.wall_time_s, 1e-9):.0f}× faster")
    grids = [LIFT_GRIDS[1], LIFT_GRIDS[5], LIFT_GRIDS[8]] if quick else LIFT_GRIDS
    for row in lift_grids(grids):
        table.notes.append(f"lift default, {row.grid}: J = {row.objective:.3f} (better basin {row.best_known:.3f}, "
                           f"gap {row.relative_gap:+.1e}; minima seen {list(row.minima)})")
    table.notes.append("free-fall grids: 180 intervals (bspline: 48 control points); staggered = state exchange "
                       "with Aitken relaxation")
    return table
