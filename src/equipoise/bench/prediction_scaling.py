"""Benchmark: predictions on N-link chains with a spring-mass-damper, against a plain CasADi script.

The task (:func:`equipoise.prediction.tasks.chain_lift_problem`): an N-link
planar chain (2.1 m, 2 kg in all, equal rods) with the thesis's SMD at its
tip, from hanging to horizontal in 1.5 s, at rest at both ends, minimum
effort ``Σ∫ τ² dt``, Hermite–Simpson on 100 intervals, the SMD starting in
static equilibrium.

Rows per N, run one after the other in this process (interleaved: ours,
then the peer, for each N, so both see the same load):

* ``predict`` with the defaults (coarse exploration, the best minima refined);
* ``predict(..., explore=None)``: one start from the interpolated guess;
* the same start with ``SolverOptions(solver="fatrop")`` (FATROP on the NLP's
  stage form, :mod:`equipoise.prediction.stages`), for ``N ≤ 4`` only: on 8
  links it creeps and does not converge in 3000 iterations (about 150 s);
* the peer: what a CasADi user writes by hand, ``casadi.Opti`` with
  explicit dynamics ``ẋ = (v, ABA(q, v, [τ; 0]))`` (the same kernel's
  forward dynamics, springs and gravity included), compressed
  Hermite–Simpson with the controls at nodes and midpoints, Simpson
  quadrature, the same bounds, IPOPT + MUMPS at the same tolerance, from a
  linear interpolation of the boundary states; CasADi differentiates it.

Each row gives CPU time and wall time of the whole call (build + solve),
IPOPT iterations (summed over every start) and the objective; the last column
is the best objective any row found for that N.  ``predict`` solves its
independent starts in forked workers, one per core
(:mod:`equipoise.prediction.parallel`), so its CPU time is this process's
(``time.process_time``) plus its ended workers'
(``resource.getrusage(RUSAGE_CHILDREN)``).
One run per row (these are seconds to minutes each), so the figures carry
the machine's load, which is printed.  A note per N gives the cost of one
iteration: CPU time of the first 40 iterations from the interpolated guess,
IPOPT + MUMPS against FATROP, each built once and run twice, alternating.
"""

from __future__ import annotations

import os
import time

import casadi as ca
import numpy as np

from equipoise.bench.common import BenchTable
from equipoise.dynamics import kernel as K
from equipoise.errors import SolverFailedError
from equipoise.prediction import HermiteSimpson, SolverOptions, predict
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.guess import interpolated_guess
from equipoise.prediction.solve import NLPSolver
from equipoise.prediction.tasks import chain_lift_problem

INTERVALS = 100
TOL = 1e-10
FATROP_MAX_LINKS = 4  # beyond, FATROP does not converge on this task (see the module docstring)
PER_ITERATION = 40


def opti_chain(problem, intervals: int = INTERVALS, tol: float = TOL):
    """The peer: ``(objective, iterations, status)`` of the plain Opti formulation of the module docstring."""
    sysm = problem.system
    model = sysm.model
    n, m, T = sysm.nq, sysm.primary.nq, problem.horizon
    q, v, u = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("u", m)
    tau = ca.vertcat(u, ca.DM.zeros(n - m))
    f = ca.Function("f", [ca.vertcat(q, v), u], [ca.vertcat(v, K.forward_dynamics(model, q, v, tau))])
    N, h = intervals, T / intervals
    opti = ca.Opti()
    X, U, Um = opti.variable(2 * n, N + 1), opti.variable(m, N + 1), opti.variable(m, N)
    F = f.map(N + 1)(X, U)
    Xm = 0.5 * (X[:, :-1] + X[:, 1:]) + h / 8 * (F[:, :-1] - F[:, 1:])
    Fm = f.map(N)(Xm, Um)
    opti.subject_to(X[:, 1:] - X[:, :-1] - h / 6 * (F[:, :-1] + 4 * Fm + F[:, 1:]) == 0)
    J = h / 6 * (ca.sum1(ca.sum2(U[:, :-1] ** 2)) + 4 * ca.sum1(ca.sum2(Um ** 2)) + ca.sum1(ca.sum2(U[:, 1:] ** 2)))
    opti.minimize(J)
    names = problem.coordinates
    x0_e = problem.equipment_x0()
    q0 = np.array([problem.initial.q[c] for c in names])
    qT = np.array([problem.final.q[c] for c in names])
    e0 = np.concatenate([x0_e[e.name][: e.nq] for e in sysm.equipment])
    opti.subject_to(X[:, 0] == np.r_[q0, e0, np.zeros(n)])
    opti.subject_to(X[:m, -1] == qT)
    opti.subject_to(X[n:n + m, -1] == 0)
    lo, hi = problem.q_limits()
    opti.subject_to(opti.bounded(lo, X[:m, :], hi))
    s = np.linspace(0, 1, N + 1)
    opti.set_initial(X[:m, :], np.outer(q0, 1 - s) + np.outer(qT, s))
    opti.set_initial(X[m:n, :], np.tile(e0[:, None], (1, N + 1)))
    opti.solver("ipopt", {"print_time": False}, {"tol": tol, "print_level": 0, "sb": "yes", "max_iter": 3000})
    try:
        sol = opti.solve()
        st = sol.stats()
        return float(sol.value(J)), int(st["iter_count"]), st["return_status"]
    except RuntimeError:
        st = opti.stats()
        return float(opti.debug.value(J)), int(st.get("iter_count", 0)), st.get("return_status", "failed")


def _cpu() -> float:
    """CPU seconds of this process and of its ended child processes (``predict``'s workers)."""
    import resource

    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


def _timed(fn):
    c, w = _cpu(), time.perf_counter()
    out = fn()
    return _cpu() - c, time.perf_counter() - w, out


def per_iteration_ms(problem, iterations: int = PER_ITERATION) -> dict[str, float]:
    """CPU ms per iteration of IPOPT and FATROP over the first ``iterations`` from the interpolated guess."""
    form = Formulation(problem, HermiteSimpson(INTERVALS), Simultaneous())
    w0, p = form.grid.pack(interpolated_guess(form)), form.parameters()
    solvers = {k: NLPSolver(form, SolverOptions(max_iter=iterations, solver=k)) for k in ("ipopt", "fatrop")}
    best: dict[str, float] = {}
    for _ in range(2):
        for k, s in solvers.items():
            c = time.process_time()
            try:
                its = s.solve(w0, p).iterations
            except SolverFailedError as exc:  # the iteration limit: what is timed here
                its = int(exc.stats.get("iter_count") or iterations)
            ms = 1e3 * (time.process_time() - c) / max(its, 1)
            best[k] = min(best.get(k, np.inf), ms)
    return best


def _ours(problem, solver: str = "ipopt", **kw):
    r = predict(problem, transcription=HermiteSimpson(INTERVALS), solver=SolverOptions(max_iter=3000, solver=solver),
                **kw)
    its = sum(s.iterations for s in r.starts) + sum(s["iterations"] for s in (r.exploration or {}).get("starts", []))
    return r.objective, its, r.return_status


def run(*, quick: bool = False, sizes=None) -> BenchTable:
    sizes = sizes or ((2,) if quick else (2, 4, 8, 16))
    table = BenchTable(f"prediction scaling: N-link chain + SMD, hanging → horizontal in 1.5 s, "
                       f"Hermite–Simpson {INTERVALS}",
                       ["N", "solver", "CPU [s]", "wall [s]", "IPOPT iter", "objective", "status", "best J (N)"])
    load0 = os.getloadavg()
    for n in sizes:
        problem = chain_lift_problem(n)
        rows = []
        contenders = [("predict (defaults)", lambda: _ours(problem)),
                      ("predict, explore=None", lambda: _ours(problem, explore=None))]
        if n <= FATROP_MAX_LINKS:
            contenders.append(("predict, explore=None, fatrop", lambda: _ours(problem, "fatrop", explore=None)))
        contenders.append(("plain CasADi Opti + ABA", lambda: opti_chain(problem)))
        for label, fn in contenders:
            cpu, wall, (J, its, status) = _timed(fn)
            rows.append([n, label, cpu, wall, its, J, status])
        best = min(r[5] for r in rows if np.isfinite(r[5]))
        for r in rows:
            table.add(*r, best)
        ms = per_iteration_ms(problem)
        table.notes.append(f"N = {n}: one iteration costs {ms['ipopt']:.1f} ms CPU with IPOPT + MUMPS, "
                           f"{ms['fatrop']:.1f} ms with FATROP (min of 2 runs of {PER_ITERATION} iterations)")
    table.notes.append(f"load average (1, 5, 15 min) at start {tuple(round(x, 2) for x in load0)}, at end "
                       f"{tuple(round(x, 2) for x in os.getloadavg())}; one run per row, interleaved per N")
    table.notes.append("iterations: summed over every start (the defaults' coarse exploration included)")
    return table
