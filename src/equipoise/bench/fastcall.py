"""Benchmark: one forward-dynamics call from Python, equipoise's fast call vs ``pinocchio.aba``.

What a user's own loop (a controller, a custom integrator) pays per state:
:class:`equipoise.codegen.fast.Dynamics` ``.fd(q, v, tau, out=a)`` (the
generated C of the kernel's ABA through ctypes with preallocated buffers)
against ``pinocchio.aba(model, data, q, v, tau)`` from Python on the same
model (exported by :mod:`equipoise.export.pinocchio`), for the thesis model
and planar chains of N = 8, 32, 128 links.  Where the model has joint
springs, Pinocchio's side adds them in NumPy (its models have none), as a
user would.

Timing: each round calls each side ``CALLS`` times on the same random
state, the two sides alternating round by round; CPU time
(``time.process_time``) and wall time are both recorded, and the table shows
the median and the minimum over the rounds in µs per call, with the load
average before and after.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from equipoise.bench.common import BenchTable
from equipoise.bench.dynamics import _springs
from equipoise.cases import get_case
from equipoise.codegen.fast import Dynamics
from equipoise.model.builders import planar_chain

CALLS = 2000
ROUNDS = 15
COLUMNS = ["model", "nv", "equipoise fd [µs] CPU median", "CPU min", "wall median",
           "pinocchio.aba [µs] CPU median", "CPU min", "wall median", "ratio (CPU medians)", "max rel. diff",
           "faster"]


def _models(quick: bool):
    out = [("two-link + SMD", get_case("two-link-smd").system.model)]
    for n in ((8,) if quick else (8, 32, 128)):
        out.append((f"chain N={n}", planar_chain([1.0] * n, [1.0] * n, name=f"chain{n}")))
    return out


def _rounds(fns, calls: int, rounds: int):
    cpu = [[] for _ in fns]
    wall = [[] for _ in fns]
    for f in fns:
        f()
    for _ in range(rounds):
        for f, c, w in zip(fns, cpu, wall):
            t0, w0 = time.process_time(), time.perf_counter()
            for _ in range(calls):
                f()
            c.append((time.process_time() - t0) / calls * 1e6)
            w.append((time.perf_counter() - w0) / calls * 1e6)
    return cpu, wall


def run(*, quick: bool = False) -> BenchTable:
    import pinocchio as pin

    from equipoise.export.pinocchio import to_pinocchio

    table = BenchTable("fast single call: forward dynamics from Python, equipoise Dynamics.fd vs pinocchio.aba",
                       COLUMNS)
    load0 = os.getloadavg()
    rng = np.random.default_rng(0)
    calls, rounds = (200, 3) if quick else (CALLS, ROUNDS)
    for label, model in _models(quick):
        dyn = Dynamics(model)
        ex = to_pinocchio(model)
        perm = ex.v_index
        k, c, q0 = _springs(model, perm)
        springs = bool(np.any(k) or np.any(c))
        data = ex.model.createData()
        q, v, u = rng.normal(size=(3, model.nv))
        qp, vp, up = (np.zeros(model.nv) for _ in range(3))
        qp[perm], vp[perm], up[perm] = q, v, u
        a = np.empty(model.nv)
        fd = dyn.fd
        if springs:
            def pin_call():
                return pin.aba(ex.model, data, qp, vp, up - k * (qp - q0) - c * vp)
        else:
            def pin_call():
                return pin.aba(ex.model, data, qp, vp, up)
        ours = fd(q, v, u, out=a)
        theirs = np.asarray(pin_call())[perm]
        diff = float(np.max(np.abs(ours - theirs)) / max(1.0, float(np.max(np.abs(theirs)))))
        (c_o, c_p), (w_o, w_p) = _rounds([lambda: fd(q, v, u, out=a), pin_call], calls, rounds)
        mo, mp = statistics.median(c_o), statistics.median(c_p)
        table.add(label, model.nv, mo, min(c_o), statistics.median(w_o), mp, min(c_p), statistics.median(w_p),
                  mp / mo, diff, "yes" if mo < mp else "no")
    table.notes.append(f"µs per call: {calls} calls per round, {rounds} rounds, the two sides alternating; "
                       f"CPU time (process_time) medians and minima, wall-time medians; load average "
                       f"{load0[0]:.2f} before, {os.getloadavg()[0]:.2f} after")
    table.notes.append("ratio > 1: equipoise is faster; Pinocchio's side adds the model's joint springs in NumPy "
                       "where it has any (the thesis model)")
    return table
