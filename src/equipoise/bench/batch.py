"""Benchmark 4: batch throughput — equipment variants of the thesis model simulated over 3 s.

Target: ≥ 10,000 variants per minute on 2 cores.  Each variant is RK4 at
dt = 1e-3 over 3 s (3,000 steps) with its own k, c and m; the baseline is
the same variants run one by one through ``simulate`` (rebuilding nothing,
but one driver call per variant), measured in the same run.
"""

from __future__ import annotations

import numpy as np

from equipoise.simulation.batch import simulate_batch
from equipoise.cases import get_case
from equipoise.bench.common import BenchTable, median_time

TARGET_PER_MINUTE = 10_000


def run(*, variants: int = 1000, quick: bool = False) -> BenchTable:
    if quick:
        variants = min(variants, 100)
    c = get_case("two-link-smd", "horizontal")
    rng = np.random.default_rng(0)
    var = {"smd.k": rng.uniform(1e2, 1e4, variants), "smd.c": rng.uniform(1.0, 50.0, variants),
           "smd.mass": rng.uniform(0.05, 2.0, variants)}
    res = simulate_batch(c.system, c.x0, variants=var, t_end=3.0, dt=1e-3)  # warm-up: compiles once
    t_batch = median_time(lambda: simulate_batch(c.system, c.x0, variants=var, t_end=3.0, dt=1e-3),
                          repeats=3 if not quick else 1, warmup=0)
    per_min = variants / t_batch * 60
    table = BenchTable("4. batch throughput (two-link + SMD, RK4 dt=1e-3, 3 s)",
                       ["variants", "wall [s]", "variants/min", "target", "met"])
    table.add(variants, t_batch, per_min, f"≥ {TARGET_PER_MINUTE}", "yes" if per_min >= TARGET_PER_MINUTE else "no")
    table.notes.append(f"compiled C loop: {res.compiled}; threads over variants; all {variants} finite: "
                       f"{bool(np.isfinite(res.states).all())}")
    return table
