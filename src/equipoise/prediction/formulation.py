"""A prediction problem, a transcription and a coupling, assembled into one structured NLP.

Decision vector: the grid's ``w`` (see :mod:`.collocation` and
:mod:`.bspline`; :attr:`Formulation.layout` prints it for an instance).

Constraint vector ``g`` (the order IPOPT sees)::

    g = [ D w                      defects of the transcription (and its midpoint-control
                                   rows, ``HermiteSimpson(interpolate_controls=True)``), = 0
          T w                      boundary conditions, waypoints (in problem order:
                                   initial, waypoints, final; q before v, coordinates in
                                   model order), periodicity (q then v), then the
                                   equipment's initial state (simultaneous coupling
                                   only), = prescribed values
          r(y_j, p_j), j = 0..S-1  per sample: with torques as variables,
                                   [ID_body − tau (= 0); ID_equipment (= 0)];
                                   with torques from inverse dynamics (B-splines),
                                   [ID_equipment (= 0); tau (within the torque limits)] ]

Parameters per sample ``p_j = [Z_j (staggered only: wrenches 6E or equipment states); objective parameters]``.
Simple bounds: joint limits on the coordinates (at nodes, or on the B-spline
control points) and torque limits on torque variables.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sps

from equipoise.system.monolithic import SystemFunctions
from equipoise.prediction.constraints import PathContext, sample_mask
from equipoise.prediction.coupling import Coupling, PointDynamics, Simultaneous, point_dynamics
from equipoise.prediction.nlp import StructuredNLP
from equipoise.prediction.objectives import PointSymbols
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.transcription import Grid, Sizes, Transcription


@dataclass(frozen=True, eq=False)
class Formulation:
    """The NLP of ``problem`` under ``transcription`` and ``coupling`` (see the module docstring)."""

    problem: PredictionProblem
    transcription: Transcription
    coupling: Coupling

    # -- sizes and the grid ---------------------------------------------------------
    @cached_property
    def dynamics(self) -> PointDynamics:
        return point_dynamics(self.problem.system, self.coupling)

    @property
    def simultaneous(self) -> bool:
        return isinstance(self.coupling, Simultaneous)

    @cached_property
    def sizes(self) -> Sizes:
        d = self.dynamics
        nt = d.n_primary if self.transcription.torques_are_variables else 0
        if self.problem.contacts is not None:  # contact forces ride in each sample's torque block
            if not (nt and self.simultaneous):
                raise ValueError("contact forces as decision variables need direct collocation "
                                 "(torques as variables) and simultaneous coupling")
            nt += self.problem.contacts.n_forces
        return Sizes(d.n_primary, d.nc - d.n_primary, nt)

    @cached_property
    def grid(self) -> Grid:
        return self.transcription.grid(self.problem.horizon, self.sizes)

    @property
    def layout(self) -> str:
        return self.grid.layout

    @cached_property
    def n_objective_param(self) -> list[int]:
        return [o.n_param(self.problem.coordinates) for o in self.problem.objectives]

    @property
    def n_param(self) -> int:
        return self.dynamics.n_param + sum(self.n_objective_param)

    # -- the pointwise Function --------------------------------------------------------
    def _split(self, y):
        nc, nt = self.sizes.nc, self.sizes.n_torques
        return y[:nc], y[nc:2 * nc], y[2 * nc:3 * nc], (y[3 * nc:3 * nc + nt] if nt else None)

    @cached_property
    def _tau_limited(self) -> bool:
        return bool(np.any(np.isfinite(self.problem.tau_limits())))

    @cached_property
    def point(self) -> ca.Function:
        """``point(y, p) -> (r, l)`` (see :mod:`.nlp`)."""
        y, p = ca.SX.sym("y", self.grid.ny), ca.SX.sym("p", self.n_param)
        return ca.Function("point", [y, p], list(self._point_exprs(y, p)), ["y", "p"], ["r", "l"])

    def _point_exprs(self, y, p, terms: bool = False):
        q, v, a, tau_var = self._split(y)
        nd = self.dynamics.n_param
        tau_id, res = self.dynamics.fn(q, v, a, p[:nd])
        forces, contacts = None, self.problem.contacts
        if contacts is not None:  # ID(q, v, a) − Jᵀ F on every coordinate
            m0 = self.sizes.n_primary
            forces, tau_var = tau_var[m0:], tau_var[:m0]
            Q = contacts.generalized_forces(self.problem.system.model, q, forces)
            tau_id, res = tau_id + Q[:m0], res + Q[m0:]
        if tau_var is not None:
            r, tau = ca.vertcat(tau_id - tau_var, res), tau_var
        else:
            r, tau = ca.vertcat(res, tau_id) if self._tau_limited else res, tau_id
        m = self.sizes.n_primary
        if self.problem.all_path_constraints:
            ctx = PathContext(self.problem.system, self.coupling, q, v, a, tau, p[:nd], forces)
            r = ca.vertcat(r, *[c.expression(ctx) for c in self.problem.all_path_constraints])
        sym = PointSymbols(q[:m], v[:m], a[:m], tau, self.problem.coordinates, self.problem.tau_limits(),
                           self.problem.rotational)
        parts, k = [], nd
        for obj, npar in zip(self.problem.objectives, self.n_objective_param):
            parts.append(obj.weight * obj.integrand(sym, p[k:k + npar]))
            k += npar
        return (r, ca.vertcat(*parts)) if terms else (r, sum(parts))

    @cached_property
    def objective_terms(self) -> ca.Function:
        """``(y, p) -> weighted integrand of each objective term`` at one sample."""
        y, p = ca.SX.sym("y", self.grid.ny), ca.SX.sym("p", self.n_param)
        return ca.Function("terms", [y, p], [self._point_exprs(y, p, terms=True)[1]])

    # -- linear constraints, bounds -------------------------------------------------------
    @cached_property
    def _targets(self) -> tuple[sps.csr_matrix, np.ndarray, list[str]]:
        rows, vals, labels = [], [], []
        names = self.problem.coordinates
        for tgt in self.problem.targets():
            for order, d in ((0, tgt.q), (1, tgt.v)):
                for c in names:
                    if c in d:
                        rows.append(self.grid.value_row(names.index(c), order, tgt.time))
                        vals.append(d[c]), labels.append(f"{'q' if order == 0 else 'v'}.{c}(t={tgt.time:g})")
        per = self.problem.periodic
        if per is not None:  # q_c(T) − q_swap(c)(0) = shift_c, v_c(T) − v_swap(c)(0) = 0
            rep = self.problem.system.coordinate_names[: self.sizes.nc]
            T = self.problem.horizon
            for order in (0, 1):
                for i, c in enumerate(rep):
                    j = rep.index(per.swap.get(c, c)) if per.swap.get(c, c) in rep else None
                    if j is None:
                        raise ValueError(f"periodic.swap.{c}: '{per.swap[c]}' is not a coordinate this coupling "
                                         "represents (staggered coupling: the body's only)")
                    rows.append(self.grid.value_row(i, order, T) - self.grid.value_row(j, order, 0.0))
                    vals.append(per.shift.get(c, 0.0) if order == 0 else 0.0)
                    labels.append(f"periodic {'q' if order == 0 else 'v'}.{c}")
        start = self.problem.equipment_initial
        if start in ("rest", "free") and not self.simultaneous and self.problem.system.equipment:
            raise ValueError(f"equipment_initial '{start}' leaves the equipment's start to the optimiser, "
                             "which staggered coupling's re-simulation cannot; use simultaneous coupling")
        if start == "free":
            pass
        elif self.simultaneous and self.problem.equipment_initial == "rest":
            sysm = self.problem.system
            for e in sysm.equipment:  # at rest with no acceleration: its equilibrium, in the pose found
                s = sysm.equipment_slice(e.name)
                for order in (1, 2):
                    for i in range(e.nq):
                        rows.append(self.grid.value_row(s.start + i, order, 0.0))
                        vals.append(0.0), labels.append(f"{e.name} {'v' if order == 1 else 'a'}0[{i}]")
        elif self.simultaneous:
            x0 = self.problem.equipment_x0()
            sysm = self.problem.system
            for e in sysm.equipment:
                s = sysm.equipment_slice(e.name)
                for order in (0, 1):
                    for i in range(e.nq):
                        rows.append(self.grid.value_row(s.start + i, order, 0.0))
                        vals.append(x0[e.name][order * e.nq + i]), labels.append(f"{e.name} x0[{order * e.nq + i}]")
        A = sps.vstack(rows, format="csr") if rows else sps.csr_matrix((0, self.grid.nw))
        return A, np.array(vals, float), labels

    @cached_property
    def _interpolation(self) -> sps.csr_matrix:
        """The transcription's midpoint-control rows (``= 0``), for the torques not fixed by bounds."""
        if not getattr(self.transcription, "interpolate_controls", False) or not self.sizes.n_torques:
            return sps.csr_matrix((0, self.grid.nw))
        lo, hi = self.bounds_x
        base = self.grid.iz(0, 3 * self.sizes.nc)
        free = [j for j in range(self.sizes.n_torques) if lo[base + j] < hi[base + j]]
        return self.grid.midpoint_interpolation(free)

    @cached_property
    def defects(self) -> sps.csr_matrix:
        """The transcription's defect rows and its midpoint-control rows, all ``= 0``."""
        return sps.vstack([self.grid.defects, self._interpolation], format="csr")

    @cached_property
    def nlp(self) -> StructuredNLP:
        A = sps.vstack([self.defects, self._targets[0]], format="csr")
        return StructuredNLP(self.point, self.grid.Phi, self.grid.weights, A)

    @cached_property
    def bounds_x(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.problem.q_limits()
        ne = self.sizes.n_equipment
        q_lo, q_hi = np.r_[lo, np.full(ne, -np.inf)], np.r_[hi, np.full(ne, np.inf)]
        s = self.problem.tau_limits()
        t_lo, t_hi = -s, s
        c = self.problem.contacts
        if c is not None:  # no actuator on the floating base; the ground only pushes
            free = np.array([n in c.unactuated for n in self.problem.coordinates])
            t_lo, t_hi = np.where(free, 0.0, t_lo), np.where(free, 0.0, t_hi)
            f_lo, f_hi = c.force_bounds()
            t_lo, t_hi = np.r_[t_lo, f_lo], np.r_[t_hi, f_hi]
        return self.grid.bounds(q_lo, q_hi, t_lo, t_hi)

    @cached_property
    def bounds_g(self) -> tuple[np.ndarray, np.ndarray]:
        nd = self.defects.shape[0]
        vals = self._targets[1]
        n_path = sum(c.bounds()[0].size for c in self.problem.all_path_constraints)
        n_dyn = self.point.size1_out(0) - n_path
        lo_r, hi_r = np.zeros(n_dyn), np.zeros(n_dyn)
        if not self.transcription.torques_are_variables and self._tau_limited:
            s = self.problem.tau_limits()
            lo_r[-s.size:], hi_r[-s.size:] = -s, s
        S = self.grid.times.size
        lo_R, hi_R = np.tile(lo_r[:, None], (1, S)), np.tile(hi_r[:, None], (1, S))
        if n_path:  # each constraint's rows: its bounds where it applies, free elsewhere
            blocks_lo, blocks_hi = [lo_R], [hi_R]
            for c in self.problem.all_path_constraints:
                b_lo, b_hi = c.bounds()
                mask = sample_mask(c, self.grid.times)
                blocks_lo.append(np.where(mask, np.asarray(b_lo, float)[:, None], -np.inf))
                blocks_hi.append(np.where(mask, np.asarray(b_hi, float)[:, None], np.inf))
            lo_R, hi_R = np.vstack(blocks_lo), np.vstack(blocks_hi)
        lo = np.r_[np.zeros(nd), vals, lo_R.T.reshape(-1)]
        hi = np.r_[np.zeros(nd), vals, hi_R.T.reshape(-1)]
        return lo, hi

    # -- parameters ----------------------------------------------------------------------
    @cached_property
    def objective_parameters(self) -> np.ndarray:
        """``n_objective_param × S`` values at the sample times."""
        pr = self.problem
        blocks = [o.parameters(pr.coordinates, pr.rotational, self.grid.times) for o in pr.objectives]
        return np.vstack(blocks) if blocks else np.zeros((0, self.grid.times.size))

    def parameters(self, Z: np.ndarray | None = None) -> np.ndarray:
        """The NLP parameter vector; ``Z`` is staggered coupling's exchanged history at the samples."""
        S = self.grid.times.size
        nd = self.dynamics.n_param
        Z = np.asarray(Z, float).reshape(nd, S) if nd else np.zeros((0, S))
        return np.vstack([Z, self.objective_parameters]).T.reshape(-1)

    # -- evaluation of a solution ---------------------------------------------------------
    def samples(self, w) -> np.ndarray:
        """``ny × S`` sample values of a decision vector."""
        return (self.grid.Phi @ np.asarray(w, float)).reshape(self.grid.times.size, self.grid.ny).T

    def objective_breakdown(self, w, p) -> dict[str, float]:
        Y = self.samples(w)
        P = np.asarray(p, float).reshape(self.grid.times.size, self.n_param).T
        L = np.asarray(self.objective_terms.map(Y.shape[1])(Y, P), float).reshape(-1, Y.shape[1])
        return {o.label: float(L[i] @ self.grid.weights) for i, o in enumerate(self.problem.objectives)}

    @cached_property
    def wrench_function(self) -> ca.Function:
        """``(x, a) -> wrenches (6E)`` of the assembled system, for sampled output."""
        n = self.problem.system.nq
        x, a = ca.SX.sym("x", 2 * n), ca.SX.sym("a", n)
        return ca.Function("wrenches", [x, a], [SystemFunctions(self.problem.system).wrench_expr(x, a)])

    @cached_property
    def torque_function(self) -> ca.Function:
        """``(q, v, a, p_dyn) -> tau`` of the body by inverse dynamics, for sampled output."""
        nc, nd = self.sizes.nc, self.dynamics.n_param
        q, v, a, p = (ca.SX.sym(s, n) for s, n in (("q", nc), ("v", nc), ("a", nc), ("p", nd)))
        tau = self.dynamics.fn(q, v, a, p)[0]
        if self.problem.contacts is not None:  # guesses: no contact force yet
            tau = ca.vertcat(tau, ca.SX.zeros(self.problem.contacts.n_forces))
        return ca.Function("tau", [q, v, a, p], [tau])
