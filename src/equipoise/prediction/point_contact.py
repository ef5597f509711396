"""Contact forces as decision variables: a floating-base body standing on contact points.

Where the body's base floats (``human(base="floating")``), the ground closes a
loop the tree cannot hold, so the contact forces become unknowns of the NLP,
as in Moco and bioptim.  :class:`PointContacts` names the contact points
(body sites, such as ``heel`` and ``toe``), the coordinates no actuator drives
(the floating base's) and the friction coefficient.  With it on the problem
(``PredictionProblem.contacts``), each sample's torque block grows by the
forces ``F_k = (F_x, F_y)`` (sagittal) of every point, and the equations of
motion become

    ID(q, v, a) − Σ_k J_kᵀ F_k = [tau; 0]

(``Q = Jᵀ W``, the same way an equipment load enters), with ``tau = 0`` on
the unactuated coordinates (simple bounds).  :class:`PointContacts` is also
a path constraint; its rows at every sample are

* stance: each point's world position stays where it is at the reference
  pose (``x`` and ``y`` of the first point, ``y`` of the others: two points
  on one rigid foot would otherwise repeat their distance), and its velocity
  likewise is zero;
* unilateral: ``F_y ≥ 0`` (a simple bound on the variable);
* friction pyramid: ``μ F_y ∓ F_x ≥ 0``.

With a heel and a toe point, the centre of pressure ``Σ x_k F_y,k / Σ F_y,k``
lies between them by construction.  The floor is ``y = 0`` and gravity
along ``−y`` (sagittal bodies only).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.dynamics.records import Wrench
from equipoise.prediction.constraints import PathConstraint, PathContext

FORCE_AXES = ("Fx", "Fy")


@dataclass(frozen=True, eq=False)
class PointContacts(PathConstraint):
    """Contact points ``sites`` with the ground, their forces decision variables (module docstring).

    ``unactuated``: coordinates with no actuator (their torque is zero);
    ``friction``: ``μ``; ``reference``: the body coordinates (name → value) of
    the pose that places the points (default: every coordinate 0, standing).
    """

    sites: tuple = ("heel", "toe")
    unactuated: tuple = ("pelvis_tx", "pelvis_ty", "pelvis_tilt")
    friction: float = 0.8
    reference: dict | None = None
    label: str = "contacts"
    times = None

    def __post_init__(self):
        object.__setattr__(self, "sites", tuple(self.sites))
        object.__setattr__(self, "unactuated", tuple(self.unactuated))

    @property
    def n_forces(self) -> int:
        return len(FORCE_AXES) * len(self.sites)

    def force_names(self) -> list[str]:
        return [f"contact.{s}.{a}" for s in self.sites for a in FORCE_AXES]

    def points_W(self, body) -> np.ndarray:
        """The points' world positions at the reference pose (rows: sites; m)."""
        q = np.array([(self.reference or {}).get(c, 0.0) for c in body.coordinate_names])
        return np.array([np.asarray(ca.DM(K.site_kinematics(body, s, ca.DM(q)).p_WS)).ravel() for s in self.sites])

    def generalized_forces(self, model, q, F):
        """``−Σ J_kᵀ F_k`` on every coordinate of ``model`` (RNEA with only the contact wrenches)."""
        wr = {}
        for k, s in enumerate(self.sites):
            f = ca.vertcat(F[2 * k], F[2 * k + 1], 0)
            wr[s] = Wrench(f, ca.DM.zeros(3, 1))
        z = ca.DM.zeros(model.nv, 1)
        return K.rnea(model, q, z, z, wrenches=wr, gravity=False)

    def expression(self, ctx: PathContext) -> ca.SX:
        body = ctx.system.primary
        kins = K.sites_kinematics(body, K.forward_kinematics(body, ctx.q_body), self.sites)
        rows = []
        for k, kin in enumerate(kins):
            p, v = kin.p_WS, kin.v_WS
            rows += [p[0], p[1]] if k == 0 else [p[1]]
        F = ctx.forces
        for k in range(len(self.sites)):
            fx, fy = F[2 * k], F[2 * k + 1]
            rows += [self.friction * fy - fx, self.friction * fy + fx]
        return ca.vertcat(*rows)

    def bounds(self):
        P = self._points
        lo = []
        for k in range(len(self.sites)):
            lo += [P[0, 0], P[0, 1]] if k == 0 else [P[k, 1]]
        n_stance = len(lo)
        lo = np.r_[lo, np.zeros(2 * len(self.sites))]
        hi = np.r_[lo[:n_stance], np.full(2 * len(self.sites), np.inf)]
        return lo, hi

    def force_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Simple bounds on the force variables: ``F_y ≥ 0``, ``F_x`` free."""
        lo = np.tile([-np.inf, 0.0], len(self.sites))
        return lo, np.full(lo.size, np.inf)

    def problems(self, problem) -> list[str]:
        body = problem.system.primary
        where = f"constraints.{self.label}"
        names = set(body.coordinate_names)
        sites = {s.name for s in body.sites}
        out = [f"{where}: no body site '{s}'" for s in self.sites if s not in sites]
        out += [f"{where}.unactuated: no body coordinate '{c}'" for c in self.unactuated if c not in names]
        if not self.sites:
            out.append(f"{where}: needs at least one contact point")
        if not (np.isfinite(self.friction) and self.friction > 0):
            out.append(f"{where}.friction: must be a finite number > 0, got {self.friction}")
        g = np.asarray(body.gravity, float)
        if not (abs(g[0]) < 1e-12 and abs(g[2]) < 1e-12 and g[1] < 0):
            out.append(f"{where}: the floor is y = const, so gravity must point along -y, got {g.tolist()}")
        if not out:
            object.__setattr__(self, "_points", self.points_W(body))
        return out
