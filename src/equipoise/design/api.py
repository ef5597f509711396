"""Sensitivities of a prediction's optimum to named design parameters: the public call.

::

    s = design_sensitivities(lift_problem(), ["smd.mass", "smd.k", "smd.site_x"])
    s.dJ["smd.mass"]                 # dJ*/dm (objective units per kg)
    s.dq["smd.k"]["theta2"]          # d theta2(t)/dk at the samples

The optimum is found by :func:`~equipoise.prediction.solve.predict` (with its
exploration of distinct minima) and polished on the design NLP
(:mod:`.formulation`); the sensitivities follow from one KKT solve (:mod:`.sensitivity`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.solve import SolverOptions, predict
from equipoise.prediction.transcription import Transcription
from equipoise.design.duration import DURATION, duration_extra, duration_parameter
from equipoise.design.formulation import DesignNLP
from equipoise.design.parameters import DesignParameter, nominal, resolve
from equipoise.design.sensitivity import Sensitivities, sensitivities
from equipoise.design.solve import DesignSolution, solve_fixed


@dataclass(frozen=True, eq=False)
class DesignSensitivity:
    """The optimum at the nominal design and its derivatives with respect to each parameter.

    ``dJ[name]``: ``dJ*/dθ``; ``dq[name][coordinate]`` and ``dtau[name][coordinate]``: the derivative of
    the optimal coordinate and torque at each sample time ``times``; ``one_sided[name]`` as in
    :class:`~equipoise.design.sensitivity.Sensitivities`; ``solve`` is the polishing solve, ``raw`` the
    linear-algebra record (``dw``, the active set, the cost).
    """

    params: tuple[DesignParameter, ...]
    objective: float
    times: np.ndarray
    dJ: dict[str, float]
    dq: dict[str, dict[str, np.ndarray]]
    dtau: dict[str, dict[str, np.ndarray]]
    one_sided: dict[str, str]
    solve: DesignSolution
    raw: Sensitivities
    nlp: DesignNLP = field(repr=False)
    status: str = "success"

    def rows(self) -> list[dict]:
        """One row per parameter: value, dJ*/dθ, the elasticity, and the largest |dq|, |dτ| per coordinate."""
        out = []
        for p in self.params:
            row = {"parameter": p.name, "unit": p.unit, "value": p.nominal, "dJ_dp": self.dJ[p.name],
                   "elasticity": self.dJ[p.name] * p.nominal / self.objective if self.objective else np.nan,
                   "one_sided": self.one_sided[p.name]}
            for c, v in self.dq[p.name].items():
                row[f"max_abs_d{c}_dp"] = float(np.max(np.abs(v)))
            for c, v in self.dtau[p.name].items():
                row[f"max_abs_dtau_{c}_dp"] = float(np.max(np.abs(v)))
            out.append(row)
        return out


def _torque_rates(dnlp: DesignNLP, w, theta, dYs) -> np.ndarray:
    """``dτ/dp`` at every sample, ``len(dYs) × m × S``, from each parameter's ``dY`` (``S × ny``); the first
    ``nθ`` are the design parameters, whose explicit effect on inverse-dynamics torques is added."""
    f = dnlp.form
    ny, nth, S, m = f.grid.ny, dnlp.nth, f.grid.times.size, f.sizes.n_primary
    y, th, po = ca.SX.sym("y", ny), ca.SX.sym("th", nth), ca.SX.sym("po", f.n_param - nth)
    q, v, a, tau_var = f._split(y)
    tau = tau_var if tau_var is not None else f.dynamics.fn(q, v, a, ca.vertcat(th, po)[:nth])[0]
    J = ca.Function("dtau", [y, th], [ca.jacobian(tau, ca.vertcat(y, th))])
    Y = f.samples(w)
    Jm = np.asarray(J.map(S)(Y, np.repeat(np.asarray(theta, float)[:, None], S, axis=1)), float)
    Jm = Jm.reshape(m, S, ny + nth)  # map stacks the samples' Jacobians side by side
    out = np.empty((len(dYs), m, S))
    for i, dY in enumerate(dYs):
        out[i] = np.einsum("msk,sk->ms", Jm[:, :, :ny], dY) + (Jm[:, :, ny + i] if i < nth else 0.0)
    return out


def design_sensitivities(problem: PredictionProblem, parameters: Sequence[str], *,
                         transcription: Transcription | None = None, solver: SolverOptions | None = None,
                         guess=None, start=None) -> DesignSensitivity:
    """Sensitivities of ``problem``'s optimum to ``parameters``: names ``<item>.<quantity>``
    (:mod:`.parameters`) and ``"duration"``, the task's horizon (:mod:`.duration`).

    ``start`` is a :class:`~equipoise.prediction.result.PredictionResult` on ``transcription``'s grid to
    polish (by default :func:`predict` finds it, from ``guess``).
    """
    transcription = transcription or HermiteSimpson()
    params = resolve(problem.system, parameters, skip=(DURATION,))
    duration = DURATION in [str(n) for n in parameters]
    dnlp = DesignNLP(problem, params, transcription)
    if start is None:
        start = predict(problem, transcription=transcription, solver=solver, guess=guess)
    theta = nominal(params)
    sol = solve_fixed(dnlp, theta, start.w, options=solver)
    return sensitivities_at(dnlp, sol, duration=duration)


def sensitivities_at(dnlp: DesignNLP, sol: DesignSolution, *, duration: bool = False) -> DesignSensitivity:
    """The :class:`DesignSensitivity` of a fixed-design solution ``sol`` (and of the duration, if asked)."""
    params, f = dnlp.form.params, dnlp.form
    extra, dPhi = (), None
    if duration:
        e, dPhi = duration_extra(dnlp, sol.w, sol.theta, sol.lam_g)
        extra, params = (e,), (*params, duration_parameter(f.problem))
    s = sensitivities(dnlp, sol.w, sol.theta, sol.lam_g, sol.lam_x, extra=extra)
    S, ny = f.grid.times.size, f.grid.ny
    coords = f.problem.coordinates
    dYs = []
    for i in range(len(params)):
        d = f.grid.Phi @ s.dw[:, i]
        if i >= dnlp.nth:  # the samples move with the duration: at fixed t/T
            d = d + dPhi @ sol.w
        dYs.append(d.reshape(S, ny))
    dtau = _torque_rates(dnlp, sol.w, sol.theta, dYs)
    dq, dt = {}, {}
    for i, p in enumerate(params):
        dq[p.name] = {c: dYs[i][:, k] for k, c in enumerate(coords)}
        dt[p.name] = {c: dtau[i, k] for k, c in enumerate(coords)}
    return DesignSensitivity(tuple(params), sol.objective, f.grid.times.copy(), dict(zip(s.names, map(float, s.dJ))),
                             dq, dt, dict(zip(s.names, s.one_sided)), sol, s, dnlp)
