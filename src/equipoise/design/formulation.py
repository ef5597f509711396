"""A prediction whose equipment parameters are NLP symbols: one build serves every design.

:class:`DesignFormulation` is the prediction's :class:`~equipoise.prediction.formulation.Formulation`
(simultaneous coupling) with the design parameters ``θ`` (:mod:`.parameters`)
in each sample's parameter vector, ``p_j = [θ; objective parameters]``, so the
pointwise dynamics are those of the model with ``θ`` in place of the numbers.

A static-equilibrium start depends on ``θ`` (a heavier mass hangs lower), so
the equipment's initial coordinates are not prescribed values here but the
equilibrium itself, a few extra constraint rows
``h(w, θ) = ID_equipment(q(0), 0, 0; θ) = 0`` after the pointwise rows; the
initial rates stay prescribed (zero).  The constraint vector is therefore
``g = [A w; vec(R); h]``.

:class:`DesignNLP` builds two NLPs on this formulation, both with exact
derivatives assembled from the structured pointwise ones (:mod:`equipoise.prediction.nlp`)
plus CasADi's derivatives of the few ``h`` rows:

* the *fixed-design* NLP in ``w`` with ``θ`` as its parameter;
* the *co-design* NLP in ``z = [w; θ]`` (``θ`` appended to every sample's
  ``y``, so the pointwise Hessian holds the motion-design cross terms).

The co-design NLP's derivatives at ``[w*; θ]`` are also what the sensitivities need (:mod:`.sensitivity`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import casadi as ca
import numpy as np
import scipy.sparse as sps

from equipoise.dynamics import kernel as K
from equipoise.errors import InputError
from equipoise.prediction.coupling import PointDynamics, Simultaneous
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.nlp import StructuredNLP, to_dm
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.transcription import Transcription
from equipoise.design.parameters import DesignParameter, symbolic_model


@dataclass(frozen=True, eq=False)
class DesignFormulation(Formulation):
    """The formulation with ``θ = params`` symbolic (see the module docstring)."""

    params: tuple[DesignParameter, ...] = ()

    def __post_init__(self):
        parent = getattr(super(), "__post_init__", None)
        if parent is not None:
            parent()
        if not isinstance(self.coupling, Simultaneous):
            raise InputError("design: sensitivities and co-design need simultaneous coupling")

    @property
    def n_theta(self) -> int:
        return len(self.params)

    @property
    def equilibrium_start(self) -> bool:
        return self.problem.equipment_initial == "equilibrium" and bool(self.problem.system.equipment)

    @cached_property
    def dynamics(self) -> PointDynamics:
        system, params = self.problem.system, self.params
        m, n = system.primary.nq, system.nq

        def fn(q, v, a, p):
            tau = K.inverse_dynamics(symbolic_model(system, params, p), q, v, a)
            return tau[0:m], (tau[m:n] if n > m else ca.SX(0, 1))

        return PointDynamics(n, m, len(params), fn)

    @cached_property
    def _targets(self):
        A, vals, labels = Formulation._targets.func(self)
        if not self.equilibrium_start:
            return A, vals, labels
        drop = {f"{e.name} x0[{i}]" for e in self.problem.system.equipment for i in range(e.nq)}
        keep = [i for i, lab in enumerate(labels) if lab not in drop]
        return A[keep], vals[keep], [labels[i] for i in keep]

    def parameters(self, theta=None) -> np.ndarray:
        """The structured NLP's parameter vector for design ``theta``."""
        S = self.grid.times.size
        th = np.zeros(0) if theta is None else np.asarray(theta, float).reshape(-1)
        if th.size != self.n_theta:
            raise ValueError(f"design: expected {self.n_theta} parameter values, got {th.size}")
        return np.vstack([np.repeat(th[:, None], S, axis=1), self.objective_parameters]).T.reshape(-1)

    # -- the equilibrium rows --------------------------------------------------------------
    @cached_property
    def initial_rows(self) -> sps.csr_matrix:
        """``nc × nw``: the coordinates at ``t = 0`` as a linear map of ``w``."""
        return sps.vstack([self.grid.value_row(i, 0, 0.0) for i in range(self.sizes.nc)], format="csr")

    @cached_property
    def equilibrium(self) -> ca.Function:
        """``(q0, θ) -> h``: the equipment rows of the inverse dynamics at rest (empty without an equilibrium start)."""
        nc, m = self.sizes.nc, self.sizes.n_primary
        q0, th = ca.SX.sym("q0", nc), ca.SX.sym("theta", self.n_theta)
        if not self.equilibrium_start:
            return ca.Function("h", [q0, th], [ca.SX(0, 1)])
        z = ca.SX.zeros(nc)
        tau = K.inverse_dynamics(symbolic_model(self.problem.system, self.params, th), q0, z, z)
        return ca.Function("h", [q0, th], [tau[m:nc]])

    @property
    def n_h(self) -> int:
        return self.equilibrium.size1_out(0)


def _full_structured(nlp: StructuredNLP, x, p_struct, extra, options: dict, par=None, name="design"):
    """nlpsol on ``g = [g_structured(x); extra(x)]`` with the structured derivatives plus AD of ``extra``."""
    d = nlp.derivatives
    w0, p0, f0, g0 = nlp.expressions
    fg = ca.Function("fg", [w0, p0], [f0, g0])
    f, g = fg(x, p_struct)
    g_all = ca.vertcat(g, extra)
    _, gf = d["grad_f"](x, p_struct)
    _, J = d["jac_g"](x, p_struct)
    J_all = ca.vertcat(J, ca.jacobian(extra, x))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp.ng + extra.size1())
    H = d["hess_lag"](x, p_struct, lam_f, lam_g[:nlp.ng])
    if extra.size1():
        H = H + ca.triu(ca.hessian(ca.dot(lam_g[nlp.ng:], extra), x)[0])
    par = ca.MX.sym("p", 0) if par is None else par
    funcs = {
        "grad_f": ca.Function("grad_f", [x, par], [f, gf], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, par], [g_all, J_all], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_l", [x, par, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"],
                                ["triu_hess_gamma_x_x"]),
    }
    solver = ca.nlpsol(name, "ipopt", {"x": x, "p": par, "f": f, "g": g_all}, {**options, **funcs})
    return solver, funcs


def codesign_phi(Phi: sps.csr_matrix, ny: int, S: int, n_theta: int) -> sps.csr_matrix:
    """``Φ`` of ``z = [w; θ]`` with ``θ`` appended to every sample's ``y``."""
    P = Phi.tocoo()
    nw = Phi.shape[1]
    j, b = P.row // ny, P.row % ny
    rows = np.r_[j * (ny + n_theta) + b, (np.arange(S)[:, None] * (ny + n_theta) + ny + np.arange(n_theta)).ravel()]
    cols = np.r_[P.col, np.tile(nw + np.arange(n_theta), S)]
    vals = np.r_[P.data, np.ones(S * n_theta)]
    return sps.csr_matrix((vals, (rows, cols)), shape=((ny + n_theta) * S, nw + n_theta))


class DesignNLP:
    """The fixed-design and co-design NLPs of a :class:`DesignFormulation` (see the module docstring)."""

    def __init__(self, problem: PredictionProblem, params: Sequence[DesignParameter], transcription: Transcription):
        self.form = DesignFormulation(problem, transcription, Simultaneous(), tuple(params))
        f = self.form
        self.nw, self.nth = f.grid.nw, f.n_theta
        self.fixed = f.nlp
        S, ny = f.grid.times.size, f.grid.ny
        nth = self.nth
        y2, po = ca.SX.sym("y", ny + nth), ca.SX.sym("p", f.n_param - nth)
        r, ell = f.point(y2[:ny], ca.vertcat(y2[ny:], po))
        point_cd = ca.Function("point_cd", [y2, po], [r, ell], ["y", "p"], ["r", "l"])
        A_cd = sps.hstack([self.fixed.A, sps.csr_matrix((self.fixed.A.shape[0], nth))], format="csr")
        self.codesign = StructuredNLP(point_cd, codesign_phi(f.grid.Phi, ny, S, nth), f.grid.weights, A_cd)
        self.p_objective = ca.DM(np.asarray(f.objective_parameters, float).T.reshape(-1))
        lo, hi = f.bounds_x
        self.lbx, self.ubx = lo, hi
        glo, ghi = f.bounds_g
        self.lbg, self.ubg = np.r_[glo, np.zeros(f.n_h)], np.r_[ghi, np.zeros(f.n_h)]
        self._solvers: dict = {}

    @property
    def ng(self) -> int:
        return self.lbg.size

    def _h(self, w, th):
        return self.form.equilibrium(ca.mtimes(to_dm(self.form.initial_rows), w), th)

    def p_struct(self, th):
        """The fixed NLP's structured parameter vector as an expression of ``θ``."""
        S = self.form.grid.times.size
        Po = ca.reshape(self.p_objective, self.form.n_param - self.nth, S)
        return ca.vec(ca.vertcat(ca.repmat(th, 1, S), Po))

    def _extra(self, w, th, rows):
        h = self._h(w, th)
        return h if rows is None else ca.vertcat(h, ca.mtimes(to_dm(rows), w))

    def fixed_solver(self, options: dict, rows: sps.csr_matrix | None = None):
        """IPOPT on the fixed-design NLP (parameter ``θ``); ``rows`` (``k × nw``) appends linear rows ``rows @ w``."""
        key = ("fixed", repr(options), id(rows))
        if key not in self._solvers:
            w, th = ca.MX.sym("w", self.nw), ca.MX.sym("theta", self.nth)
            self._solvers[key] = (*_full_structured(self.fixed, w, self.p_struct(th), self._extra(w, th, rows),
                                                    options, par=th, name="design_fixed"), rows)
        return self._solvers[key][:2]

    def codesign_functions(self):
        """The co-design NLP's ``grad_f``, ``jac_g``, ``hess_lag`` (in ``z = [w; θ]``, no parameter)."""
        return self.codesign_solver({"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False})[1]

    def codesign_solver(self, options: dict, rows: sps.csr_matrix | None = None):
        """IPOPT on the co-design NLP in ``z = [w; θ]``; ``rows`` as for :meth:`fixed_solver`."""
        key = ("codesign", repr(options), id(rows))
        if key not in self._solvers:
            z = ca.MX.sym("z", self.nw + self.nth)
            self._solvers[key] = (*_full_structured(self.codesign, z, self.p_objective,
                                                    self._extra(z[:self.nw], z[self.nw:], rows), options,
                                                    name="design_co"), rows)
        return self._solvers[key][:2]
