"""Trade-off fronts of the effort against a second objective, by the ε-constraint method.

The second objective is either

* ``"peak:<column>"``: the peak magnitude over the samples of a coordinate
  (``smd.r``), its rate (``smd.r_dot``), its acceleration (``smd.r_ddot``) or,
  with torques as decision variables, a torque (``tau_theta1``).  All of these are
  *linear* in the decision vector, so ``|m(t_j)| ≤ ε`` is a block of linear rows
  added to the NLP; the front runs from the unconstrained peak down to
  ``fraction`` of it.  Its slope is ``dJ*/dε = −Σ_j |λ_j|`` over those rows;
* a design parameter ``"<item>.<quantity>"`` (e.g. ``smd.mass``, the carried
  mass): held at each value ``ε`` of ``values``.  Its slope is the envelope
  derivative ``∂L/∂θ`` (:mod:`.sensitivity`).

With ``bounds`` the other design parameters are optimised at every point (co-design, :mod:`.codesign`).
Each point starts warm from its neighbour's solution and multipliers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import casadi as ca
import numpy as np
import scipy.sparse as sps

from equipoise.errors import InputError, SolverFailedError
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.solve import SolverOptions, predict
from equipoise.prediction.transcription import Transcription
from equipoise.design.codesign import check_bounds
from equipoise.design.formulation import DesignNLP
from equipoise.design.parameters import nominal, resolve
from equipoise.design.solve import DesignSolution, solve_codesign, solve_fixed


@dataclass(frozen=True)
class ParetoPoint:
    """One point: the bound ``epsilon``, the optimal effort, the second objective's value, the slope ``dJ*/dε``."""

    epsilon: float
    objective: float
    measure: float
    slope: float
    theta: dict
    status: str
    return_status: str
    iterations: int
    cpu_time_s: float


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """The points of a front, in solve order; ``second`` names the second objective."""

    second: str
    points: tuple[ParetoPoint, ...]
    nlp: DesignNLP = field(repr=False)
    solutions: tuple[DesignSolution, ...] = field(repr=False, default=())
    failures: tuple[tuple[float, str], ...] = ()

    def column(self, key: str) -> np.ndarray:
        return np.array([getattr(p, key) for p in self.points], float)


def column_index(names, n_primary: int, torques_are_variables: bool, column: str) -> int:
    """Where ``column`` (a coordinate, ``_dot``, ``_ddot`` or ``tau_<coordinate>``) sits in a sample's ``y``."""
    nc = len(names)
    if column.startswith("tau_") and column[4:] in names[:n_primary]:
        if not torques_are_variables:
            raise InputError(f"second: 'peak:{column}' needs a transcription with torques as variables")
        return 3 * nc + names.index(column[4:])
    base, order = column, 0
    for suffix, o in (("_ddot", 2), ("_dot", 1)):
        if column.endswith(suffix):
            base, order = column[: -len(suffix)], o
            break
    if base not in names:
        raise InputError(f"second: 'peak:{column}' names no coordinate '{base}' (have {', '.join(names)}; "
                         "add _dot or _ddot for a rate or an acceleration, or use tau_<coordinate>)")
    return order * nc + names.index(base)


def measure_rows(nlp: DesignNLP, column: str) -> sps.csr_matrix:
    """``S × nw``: the sampled ``column`` (see :func:`column_index`) as rows of ``w``."""
    f = nlp.form
    k = column_index(f.problem.system.coordinate_names, f.sizes.n_primary, f.transcription.torques_are_variables,
                     column)
    ny, S = f.grid.ny, f.grid.times.size
    return f.grid.Phi[np.arange(S) * ny + k].tocsr()


def _envelope(nlp: DesignNLP, sol: DesignSolution) -> np.ndarray:
    """``∂L/∂θ`` at a co-design solution (the design-NLP rows only)."""
    fn = nlp.codesign_functions()
    z = np.r_[sol.w, sol.theta]
    _, gf = fn["grad_f"](z, ca.DM(0, 1))
    _, J = fn["jac_g"](z, ca.DM(0, 1))
    lam = sol.lam_g[:nlp.ng]
    return np.asarray(gf, float).ravel()[nlp.nw:] + np.asarray(ca.mtimes(J[:, nlp.nw:].T, ca.DM(lam)), float).ravel()


def pareto_front(problem: PredictionProblem, second: str, *, points: int = 7, fraction: float = 0.3,
                 values: Sequence[float] | None = None, bounds: Mapping[str, tuple[float, float]] | None = None,
                 transcription: Transcription | None = None, solver: SolverOptions | None = None,
                 start=None) -> ParetoFront:
    """The ε-constraint front of the effort against ``second`` (see the module docstring)."""
    transcription = transcription or HermiteSimpson()
    bounds = dict(bounds or {})
    peak = second.startswith("peak:")
    if not peak and values is None:
        raise InputError(f"second: a design parameter '{second}' needs the values to hold it at")
    if peak and not (0 < fraction < 1) or int(points) != points or points < 2:
        raise InputError(f"front: need 0 < fraction < 1 and points >= 2, got fraction {fraction}, points {points}")
    names = list(bounds) if peak else [second] + [k for k in bounds if k != second]
    params = resolve(problem.system, names, where="front parameters")
    free = [p for p in params if p.name in bounds and p.name != second]
    lo_f, hi_f = check_bounds(free, bounds)
    nlp = DesignNLP(problem, params, transcription)
    if start is None:
        start = predict(problem, transcription=transcription, solver=solver)
    theta0 = nominal(params)
    lo, hi = theta0.copy(), theta0.copy()
    idx = [i for i, p in enumerate(params) if p in free]
    lo[idx], hi[idx] = lo_f, hi_f
    theta0 = np.clip(theta0, lo, hi)
    rows = measure_rows(nlp, second[5:]) if peak else None

    def solve(eps, z0, warm):
        lw, hw = lo.copy(), hi.copy()
        if not peak:
            lw[0] = hw[0] = eps
        kw = {} if warm is None else {"lam_g0": warm.lam_g, "lam_x0": warm.lam_x}
        if peak:
            kw.update(rows=rows, rows_lower=-eps, rows_upper=eps)
        return solve_codesign(nlp, z0[nlp.nw:], z0[:nlp.nw], lw, hw, options=solver, **kw)

    fixed = solve_fixed(nlp, theta0, start.w, options=solver)
    z, warm = np.r_[fixed.w, theta0], None
    if peak:  # the unconstrained optimum sets the front's first bound
        first = solve(np.inf, z, None)
        top = float(np.max(np.abs(rows @ first.w)))
        eps_list = np.linspace(top, fraction * top, int(points))
        z, warm = np.r_[first.w, first.theta], first
    else:
        eps_list = np.asarray(values, float)
    out, sols, failed = [], [], []
    for eps in eps_list:
        try:
            sol = solve(float(eps), z if warm is None else np.r_[warm.w, warm.theta], warm)
        except SolverFailedError as exc:
            failed.append((float(eps), exc.return_status))
            continue
        if peak:
            lam = sol.lam_g[nlp.ng:]
            slope, meas = -float(np.sum(np.abs(lam))), float(np.max(np.abs(rows @ sol.w)))
        else:
            slope, meas = float(_envelope(nlp, sol)[0]), float(sol.theta[0])
        out.append(ParetoPoint(float(eps), sol.objective, meas, slope,
                               {p.name: float(t) for p, t in zip(params, sol.theta)}, sol.status,
                               sol.return_status, sol.iterations, sol.cpu_time_s))
        sols.append(sol)
        warm = sol
    return ParetoFront(second, tuple(out), nlp, tuple(sols), tuple(failed))
