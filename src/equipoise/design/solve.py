"""Solving the design NLPs (:mod:`.formulation`) with IPOPT: fixed design and co-design."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from equipoise.prediction.solve import SUCCESS, SolverOptions, checked_solution
from equipoise.design.formulation import DesignNLP


@dataclass(frozen=True, eq=False)
class DesignSolution:
    """One IPOPT solve of a design NLP: ``w`` (the motion), ``theta`` (the design), multipliers, status."""

    w: np.ndarray
    theta: np.ndarray
    lam_x: np.ndarray      # of w (co-design: of [w; θ])
    lam_g: np.ndarray
    objective: float
    status: str
    return_status: str
    iterations: int
    cpu_time_s: float
    wall_time_s: float
    violation: float

    def to_dict(self) -> dict:
        return {"status": self.status, "return_status": self.return_status, "objective": self.objective,
                "iterations": self.iterations, "cpu_time_s": self.cpu_time_s, "wall_time_s": self.wall_time_s,
                "constraint_violation": self.violation}


def _run(solver, args: dict, lbg, ubg, lbx, ubx):
    c0, t0 = time.process_time(), time.perf_counter()
    out = solver(**args)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    st = solver.stats()
    x, lam_x, lam_g, f, viol, status = checked_solution(out, st, lbx, ubx, lbg, ubg)
    return x, lam_x, lam_g, f, status, int(st.get("iter_count", 0)), cpu, wall, viol


def _ipopt(options: SolverOptions, warm: bool) -> dict:
    return options.options(warm=warm)


def _row_bounds(dnlp, rows, lo, hi):
    if rows is None:
        return dnlp.lbg, dnlp.ubg
    return np.r_[dnlp.lbg, np.broadcast_to(lo, rows.shape[0])], np.r_[dnlp.ubg, np.broadcast_to(hi, rows.shape[0])]


def solve_fixed(dnlp: DesignNLP, theta, w0, *, options: SolverOptions | None = None, lam_g0=None,
                lam_x0=None, rows=None, rows_lower=-np.inf, rows_upper=np.inf) -> DesignSolution:
    """The optimal motion for design ``theta`` from ``w0`` (warm when multipliers are given).

    ``rows`` (``k × nw``, sparse) adds the linear constraints ``rows_lower ≤ rows @ w ≤ rows_upper``
    after the design NLP's own rows.
    """
    options = options or SolverOptions()
    warm = lam_g0 is not None
    solver, _ = dnlp.fixed_solver(_ipopt(options, warm), rows)
    lbg, ubg = _row_bounds(dnlp, rows, rows_lower, rows_upper)
    args = dict(x0=w0, p=np.asarray(theta, float), lbx=dnlp.lbx, ubx=dnlp.ubx, lbg=lbg, ubg=ubg)
    if warm:
        args.update(lam_g0=lam_g0, lam_x0=lam_x0)
    x, lx, lg, f, status, it, cpu, wall, viol = _run(solver, args, lbg, ubg, dnlp.lbx, dnlp.ubx)
    return DesignSolution(x, np.asarray(theta, float).copy(), lx, lg, f, SUCCESS[status], status, it, cpu, wall, viol)


def solve_codesign(dnlp: DesignNLP, theta0, w0, lower, upper, *, options: SolverOptions | None = None,
                   lam_g0=None, lam_x0=None, rows=None, rows_lower=-np.inf, rows_upper=np.inf) -> DesignSolution:
    """Motion and design together, ``lower ≤ θ ≤ upper``, from ``(w0, θ0)``; ``rows`` as for :func:`solve_fixed`."""
    options = options or SolverOptions()
    warm = lam_g0 is not None
    solver, _ = dnlp.codesign_solver(_ipopt(options, warm), rows)
    lbx, ubx = np.r_[dnlp.lbx, np.asarray(lower, float)], np.r_[dnlp.ubx, np.asarray(upper, float)]
    lbg, ubg = _row_bounds(dnlp, rows, rows_lower, rows_upper)
    args = dict(x0=np.r_[w0, theta0], lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    if warm:
        args.update(lam_g0=lam_g0, lam_x0=lam_x0)
    x, lx, lg, f, status, it, cpu, wall, viol = _run(solver, args, lbg, ubg, lbx, ubx)
    n = dnlp.nw
    return DesignSolution(x[:n], x[n:], lx, lg, f, SUCCESS[status], status, it, cpu, wall, viol)
