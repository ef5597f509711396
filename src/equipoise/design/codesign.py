"""Co-design: the equipment's parameters and the motion optimised together, in one NLP.

::

    result = codesign(lift_problem(), {"smd.k": (100, 5000), "smd.c": (1, 200)})
    result.theta        # {"smd.k": ..., "smd.c": ...}, the optimal design
    result.gradient     # dJ*/dθ at the optimum: ~0 inside the bounds, signed at a bound

The co-design NLP (:mod:`.formulation`) appends ``θ`` to the decision vector
with the given bounds, so IPOPT sees exact first and second derivatives of
the effort in the motion *and* the design.  It starts from the fixed-design
optimum at the nominal design (clipped into the bounds), warm, with its
multipliers: a feasible start that is already optimal in the motion.

At the optimum the reduced gradient of ``J*`` with respect to the design is
``−λ_x`` of the design variables (stationarity of the Lagrangian in ``θ``):
zero for a parameter strictly inside its bounds, ``≥ 0`` at a lower bound,
``≤ 0`` at an upper one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from equipoise.errors import InputError
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.solve import SolverOptions, predict
from equipoise.prediction.transcription import Transcription
from equipoise.design.formulation import DesignNLP
from equipoise.design.parameters import DesignParameter, nominal, resolve
from equipoise.design.solve import DesignSolution, solve_codesign, solve_fixed


@dataclass(frozen=True, eq=False)
class CodesignResult:
    """The optimal design ``theta`` and motion, with the fixed-design optimum it started from."""

    params: tuple[DesignParameter, ...]
    theta: dict[str, float]
    objective: float
    nominal_objective: float
    gradient: dict[str, float]
    at_bound: dict[str, str]          # "lower", "upper" or ""
    lower: np.ndarray
    upper: np.ndarray
    solution: DesignSolution
    start: DesignSolution
    nlp: DesignNLP = field(repr=False)

    @property
    def status(self) -> str:
        return self.solution.status


def check_bounds(params, bounds: Mapping[str, tuple[float, float]], *, where: str = "bounds"):
    """``(lower, upper)`` arrays of ``bounds`` (one pair per parameter), each checked; one InputError per problem."""
    lo, hi = [], []
    for p in params:
        pair = bounds[p.name]
        try:
            a, b = (float(x) for x in pair)
        except (TypeError, ValueError):
            raise InputError(f"{where}.{p.name}: expected [lower, upper], got {pair!r}") from None
        if not (np.isfinite(a) and np.isfinite(b) and a < b):
            raise InputError(f"{where}.{p.name}: need finite lower < upper, got [{a}, {b}]")
        if a < p.lower or (p.kind == "mass" and a <= 0):
            raise InputError(f"{where}.{p.name}: lower bound {a} is outside the physical range "
                             f"({'> 0' if p.kind == 'mass' else '>= 0'})")
        lo.append(a), hi.append(b)
    return np.array(lo), np.array(hi)


def codesign(problem: PredictionProblem, bounds: Mapping[str, tuple[float, float]], *,
             transcription: Transcription | None = None, solver: SolverOptions | None = None, start=None,
             nlp: DesignNLP | None = None) -> CodesignResult:
    """Optimise the motion and the parameters named in ``bounds`` (``name -> (lower, upper)``) together.

    ``start``: the fixed-design :class:`~equipoise.prediction.result.PredictionResult` on
    ``transcription``'s grid (by default :func:`predict` finds it); ``nlp`` reuses a built :class:`DesignNLP`
    for the same parameters.
    """
    transcription = transcription or HermiteSimpson()
    params = nlp.form.params if nlp is not None else resolve(problem.system, list(bounds), where="bounds")
    lower, upper = check_bounds(params, bounds)
    nlp = nlp or DesignNLP(problem, params, transcription)
    if start is None:
        start = predict(problem, transcription=transcription, solver=solver)
    theta0 = np.clip(nominal(params), lower, upper)
    fixed = solve_fixed(nlp, theta0, start.w, options=solver)
    sol = solve_codesign(nlp, theta0, fixed.w, lower, upper, options=solver, lam_g0=fixed.lam_g,
                         lam_x0=np.r_[fixed.lam_x, np.zeros(len(params))])
    lam_th = sol.lam_x[nlp.nw:]
    grad = -lam_th
    span = upper - lower
    side = np.where(sol.theta - lower <= 1e-7 * span, "lower", np.where(upper - sol.theta <= 1e-7 * span, "upper", ""))
    names = [p.name for p in params]
    return CodesignResult(params, dict(zip(names, map(float, sol.theta))), sol.objective, fixed.objective,
                          dict(zip(names, map(float, grad))), dict(zip(names, map(str, side))), lower, upper,
                          sol, fixed, nlp)
