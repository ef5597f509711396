"""Benchmark 6: sweeps — whole ``run_sweep`` calls on local processes and on a Dask LocalCluster.

Rows (each the public call, wall time, the load printed):

* a ``simulate`` sweep of the thesis case (3 s, RK4 at 1e-3) over k and c, on
  2 local processes, against the plain loop a user would write (one
  ``eq.simulate`` per variant, rebuilt system, in this process);
* a ``cosimulate`` sweep of the same case (implicit scheme, H = 1e-3) on 2
  local processes against the same plain loop of ``eq.cosimulate``; the
  goal is 10,000 variants per minute on 2 cores (both sweeps run the compiled
  parametric fast path of :mod:`equipoise.sweeps.variants`);
* the same co-simulation sweep on a Dask LocalCluster of 1 and of 2 workers
  (the scaling, expected about 2x);
* the per-task overhead of each executor (no-op tasks), and the rate a
  64-core cluster would reach from the measured per-variant cost and overhead.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from equipoise.bench.common import BenchTable

TARGET_COSIM_PER_MINUTE = 10_000


def _noop(x):
    return x


def _spec(mode: str, n_k: int, batch: int):
    from equipoise.sweeps import spec_from_dict

    options = {"t_end": 3.0, "dt": 1e-3, "method": "rk4"}
    if mode == "cosimulate":
        options["scheme"] = "implicit"
    return spec_from_dict({
        "name": f"bench-{mode}", "base": {"case": "two-link-smd", "variant": "horizontal"}, "mode": mode,
        "options": options, "parameters": {"smd.k": {"range": [250.0, 4000.0], "count": n_k, "scale": "log"},
                                           "smd.c": {"values": [10.0, 30.0]}},
        "outputs": ["max_abs:smd.r", "final:theta1"], "batch": batch})


def _timed_sweep(spec, executor) -> tuple[float, int]:
    from equipoise.sweeps import run_sweep

    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        res = run_sweep(spec, out=d, executor=executor, report=False)
        wall = time.perf_counter() - t
    assert res.counts["done"] == res.counts["variants"], res.counts
    return wall, res.counts["variants"]


def _local_sweep(spec, workers: int) -> tuple[float, float, int, str]:
    """A whole sweep on a fresh pool of local processes, started and shut down inside the timing:
    ``(wall s, CPU s of this process and the workers, variants, executor)``."""
    import resource

    from equipoise.sweeps import LocalProcesses

    def cpu():
        own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime

    c, t = cpu(), time.perf_counter()
    local = LocalProcesses(workers)
    try:
        _, n = _timed_sweep(spec, local)
    finally:
        local.shutdown()
    return time.perf_counter() - t, cpu() - c, n, local.description


def _plain_loop(spec, n: int) -> float:
    """What a user writes without a sweep: rebuild and run each variant in turn, in one process."""
    from equipoise.cases.builtin import get_case
    from equipoise.coupling.master import cosimulate
    from equipoise.simulation.run import simulate
    from equipoise.sweeps.sampling import variant_table
    from equipoise.sweeps.variants import with_parameters

    c = get_case("two-link-smd", "horizontal")
    names, table = variant_table(spec)
    t = time.perf_counter()
    for row in table[:n]:
        s = with_parameters(c.system, dict(zip(names, row)))
        if spec.mode == "simulate":
            simulate(s, c.x0, t_end=3.0, dt=1e-3, method="rk4")
        else:
            cosimulate(s, c.x0, t_end=3.0, dt=1e-3, scheme="implicit")
    return (time.perf_counter() - t) / n


def _overhead(executor, n: int) -> float:
    futures = [executor.submit(_noop, i) for i in range(5)]  # warm the workers
    for f in executor.as_completed(futures):
        f.result()
    t = time.perf_counter()
    futures = [executor.submit(_noop, i) for i in range(n)]
    for f in executor.as_completed(futures):
        f.result()
    return (time.perf_counter() - t) / n


def run(*, quick: bool = False) -> BenchTable:
    from equipoise.sweeps import DaskExecutor, LocalProcesses

    n_sim, n_cos, n_plain = (25, 16, 2) if quick else (500, 1000, 4)
    table = BenchTable("6. sweeps: whole run_sweep calls (two-link + SMD, 3 s at 1e-3)",
                       ["sweep", "executor", "variants", "wall [s]", "variants/min", "plain loop [variants/min]",
                        "ratio", "target", "met"])
    load0 = os.getloadavg()[0]
    sim = _spec("simulate", n_sim, batch=max(1, n_sim // 4))
    cos = _spec("cosimulate", n_cos // 2, batch=max(1, n_cos // 8))
    cpu_ms = {}
    for label, spec in (("simulate", sim), ("cosimulate", cos)):
        wall, cpu, n, desc = _local_sweep(spec, 2)
        plain = _plain_loop(spec, n_plain)
        rate = n / wall * 60
        cpu_ms[label] = 1e3 * cpu / n
        target = label == "cosimulate"
        table.add(f"{label} (compiled fast path)", desc, n, wall, rate, 60 / plain, rate * plain / 60,
                  f"≥ {TARGET_COSIM_PER_MINUTE}" if target else "",
                  ("yes" if rate >= TARGET_COSIM_PER_MINUTE else "no") if target else "")
        if label == "cosimulate":
            plain_c = plain
    local = LocalProcesses(2)
    try:
        over_local = _overhead(local, 50 if quick else 200)
    finally:
        local.shutdown()
    per_variant = {}
    over_dask = float("nan")
    for workers in (1, 2):
        ex = DaskExecutor(local_workers=workers)
        try:
            wall, n = _timed_sweep(cos, ex)
            per_variant[workers] = wall / n
            table.add("cosimulate", ex.description, n, wall, n / wall * 60, 60 / plain_c, plain_c / (wall / n), "", "")
            if workers == 2:
                over_dask = _overhead(ex, 50 if quick else 200)
        finally:
            ex.shutdown()
    table.notes.append(f"per-task overhead (no-op task, round trip): local processes {over_local * 1e3:.2f} ms, "
                       f"dask LocalCluster {over_dask * 1e3:.2f} ms")
    table.notes.append(f"dask scaling, co-simulation: 2 workers {per_variant[1] / per_variant[2]:.2f}x the rate "
                       "of 1 (2 cores)")
    cost = per_variant[1]  # one co-simulation variant on one dask worker, its share of the overhead included (s)
    table.notes.append(f"projected 64-core cluster (dask): 64 / {cost * 1e3:.2f} ms per variant (1 worker, measured "
                       f"above) = {64 / cost * 60:,.0f} co-simulation variants/min, if the scheduler keeps up "
                       f"({over_dask * 1e3:.1f} ms per task, {cos.batch} variants per task)")
    table.notes.append("both sweeps run every variant through one parametric compiled loop (co-simulation: "
                       "equipoise.coupling.variants.CosimVariants, with cosimulate's checks on each); the plain loop "
                       "rebuilds each system and calls the public mode")
    table.notes.append("CPU per variant (this process and its workers, pool start included): "
                       + ", ".join(f"{k} {v:.2f} ms" for k, v in cpu_ms.items())
                       + f"; on two idle cores that is {2 * 60e3 / cpu_ms['cosimulate']:,.0f} co-simulation "
                         "variants/min")
    table.notes.append(f"wall time of whole calls (process pools started inside); load average "
                       f"{load0:.2f} at start, {os.getloadavg()[0]:.2f} at end (2 cores)")
    return table
