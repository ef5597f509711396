"""Cost of design sensitivities and of co-design, as fractions of one prediction solve.

Run: python benchmarks/bench_design.py [--quick]

For the thesis lift and a 4-link chain lift (Hermite–Simpson), interleaved over
``repeats`` rounds, CPU time (process) and wall time of:

* ``predict``: one solve of the prediction from the interpolated guess (no exploration, building included), the peer;
* ``fixed cold``: the fixed-design NLP alone (built once) from the interpolated guess: one IPOPT solve;
* ``sensitivities``: dJ*/dp and dz*/dp for every parameter from the optimum (one KKT factorisation);
* ``co-design``: motion and design solved together from the fixed-design optimum (the ``codesign`` call);
* ``co-design cold``: the co-design NLP alone from the interpolated guess at the nominal design, the
  like-for-like peer of ``predict``'s one solve.

Timings are medians; the load average is printed (the machine may be shared).
"""

import os
import statistics
import sys
import time

import numpy as np

from equipoise.design.api import design_sensitivities, sensitivities_at
from equipoise.design.codesign import check_bounds, codesign
from equipoise.design.solve import solve_codesign, solve_fixed
from equipoise.prediction.guess import interpolated_guess
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.solve import predict
from equipoise.prediction.tasks import chain_lift_problem, lift_problem

QUICK = "--quick" in sys.argv
REPEATS = 3 if QUICK else 7
PARAMS = ["smd.mass", "smd.k", "smd.c", "smd.site_x"]
BOUNDS = {"smd.k": (100.0, 5000.0), "smd.c": (1.0, 200.0)}


def timed(fn):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - t0


def case(label, problem, intervals):
    tr = HermiteSimpson(intervals)
    start = predict(problem, transcription=tr)
    s = design_sensitivities(problem, PARAMS, transcription=tr, start=start)  # builds and caches the NLPs
    cd = codesign(problem, BOUNDS, transcription=tr, start=start)
    rows = {"predict": [], "fixed cold": [], "sensitivities": [], "co-design": [], "co-design cold": []}
    nlp = cd.nlp
    w_cold = nlp.form.grid.pack(interpolated_guess(nlp.form))
    lo, hi = check_bounds(nlp.form.params, BOUNDS)
    th0 = np.array([p.nominal for p in nlp.form.params])
    for _ in range(REPEATS):
        _, c, w = timed(lambda: predict(problem, transcription=tr, explore=None))
        rows["predict"].append((c, w))
        _, c, w = timed(lambda: solve_fixed(nlp, th0, w_cold))
        rows["fixed cold"].append((c, w))
        _, c, w = timed(lambda: sensitivities_at(s.nlp, s.solve))
        rows["sensitivities"].append((c, w))
        _, c, w = timed(lambda: codesign(problem, BOUNDS, transcription=tr, start=start, nlp=cd.nlp))
        rows["co-design"].append((c, w))
        _, c, w = timed(lambda: solve_codesign(nlp, th0, w_cold, lo, hi))
        rows["co-design cold"].append((c, w))
    base_c = statistics.median(c for c, _ in rows["predict"])
    base_w = statistics.median(w for _, w in rows["predict"])
    print(f"\n{label}: {intervals} intervals, {s.nlp.nw} variables, {len(PARAMS)} sensitivity parameters, "
          f"co-design over {', '.join(BOUNDS)}; J* = {s.objective:.6g} -> {cd.objective:.6g}")
    fixed_c = statistics.median(c for c, _ in rows["fixed cold"])
    print(f"  {'':16s} {'CPU s':>9s} {'wall s':>9s} {'/ predict (CPU)':>16s} {'/ fixed cold (CPU)':>19s}")
    for k, v in rows.items():
        c, w = statistics.median(x for x, _ in v), statistics.median(y for _, y in v)
        print(f"  {k:16s} {c:9.4f} {w:9.4f} {c / base_c:16.3f} {c / fixed_c:19.3f}")
    print(f"  co-design IPOPT iterations: {cd.solution.iterations} (fixed design from the interpolated guess: "
          f"{predict(problem, transcription=tr, explore=None).iterations})")


if __name__ == "__main__":
    print(f"load average: {os.getloadavg()}, {os.cpu_count()} CPUs, {REPEATS} interleaved repeats")
    case("thesis lift", lift_problem(), 30 if QUICK else 50)
    case("4-link chain lift", chain_lift_problem(4), 20 if QUICK else 40)
    print(f"\nload average after: {os.getloadavg()}")
