"""Ground contact for a body standing on its feet: ground reaction, friction, centre of pressure.

The foot-fixed sagittal body (``human(base="feet")``: the foot welded to the
world) needs no contact variables: the ground reaction *is* the spatial force
that the world exerts on the tree's base, which RNEA's force pass returns
(:func:`equipoise.dynamics.kernel.rnea` with ``return_base_force``).  With
simultaneous coupling the equipment's bodies are part of the tree, so the
reaction carries their weight and inertia too; with staggered coupling the
exchanged wrenches load the body and reach the base the same way.  The weld
holds the foot in place, so the stance constraints (contact points neither
move nor slide) hold exactly; what keeps the weld physical are the rows
:class:`GroundContact` adds at every sample::

    F_y ≥ f_min                               unilateral: the ground only pushes
    μ F_y − F_x ≥ 0,   μ F_y + F_x ≥ 0        friction pyramid (|F_x| ≤ μ F_y)
    M_z + y_f F_x − (x_heel + d) F_y ≥ 0      centre of pressure ahead of the heel
    (x_toe − d) F_y − M_z − y_f F_x ≥ 0       and behind the toe

``F = (F_x, F_y, F_z)`` and ``M`` (about the world origin) are the reaction
in world axes, ``y_f`` the floor height (the heel site's), ``d`` a margin.
The centre of pressure on the floor is ``x_cop = (M_z + y_f F_x) / F_y``: the
point about which the reaction has no moment about z.  The last two rows are
that ``x_heel + d ≤ x_cop ≤ x_toe − d`` multiplied by ``F_y > 0``, which keeps
them smooth.  :func:`ground_reaction` evaluates the reaction along a solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.system.assembly import System
from equipoise.system.subsystems import site_wrenches
from equipoise.prediction.constraints import PathConstraint, PathContext


def foot_support(model, heel: str = "heel", toe: str = "toe") -> tuple[float, float, float]:
    """``(x_heel, x_toe, y_floor)`` of a foot-fixed model, in world coordinates at its (fixed) pose (m)."""
    q0 = ca.DM.zeros(model.nq, 1)
    ph = np.asarray(ca.DM(K.site_kinematics(model, heel, q0).p_WS), float).ravel()
    pt = np.asarray(ca.DM(K.site_kinematics(model, toe, q0).p_WS), float).ravel()
    return float(ph[0]), float(pt[0]), float(ph[1])


def foot_fixed_problems(model, heel: str, toe: str, where: str) -> list[str]:
    """Why ``model`` is not a body standing on a welded foot with ``heel`` and ``toe`` sites (empty if it is)."""
    roots = [i for i, p in enumerate(model.parent) if p < 0]
    if len(roots) != 1 or model.joints[roots[0]].kind != "fixed":
        return [f"{where}: ground contact needs a body whose one root is welded to the ground "
                f"(a foot-fixed model such as human(base='feet')); '{model.name}' has none"]
    root = model.bodies[roots[0]].name
    sites = {s.name: s for s in model.sites}
    out = [f"{where}: no site '{s}' on the body (have {', '.join(sites)})" for s in (heel, toe) if s not in sites]
    out += [f"{where}: site '{s}' is on '{sites[s].body}', not on the welded foot '{root}'"
            for s in (heel, toe) if s in sites and sites[s].body != root]
    if out:
        return out
    g = np.asarray(model.gravity, float)
    if not (abs(g[0]) < 1e-12 and abs(g[2]) < 1e-12 and g[1] < 0):
        out.append(f"{where}: the floor is the plane y = const, so gravity must point along -y, got {g.tolist()}")
    x_h, x_t, _ = foot_support(model, heel, toe)
    if not x_h < x_t:
        out.append(f"{where}: the heel (x = {x_h:.3f} m) must lie behind the toe (x = {x_t:.3f} m)")
    return out


def base_force(system: System, coupling, q, v, a, p_dyn):
    """``(F_W, M_W)``: the world's force on the body's welded base and its moment about the world origin."""
    if getattr(coupling, "name", "simultaneous") == "simultaneous":
        f = K.rnea(system.model, q, v, a, return_base_force=True)[1]
    else:
        primary = system.primary
        sites = tuple(e.site for e in system.equipment)
        if coupling.exchange == "wrench":
            W = p_dyn
        else:  # the exchanged equipment states: their wrench on the body's own kinematics, as coupling does
            fk = K.forward_kinematics(primary, q, v, a)
            kins = K.sites_kinematics(primary, fk, sites)
            g = tuple(float(x) for x in primary.gravity)
            parts, o = [], 0
            for e, kin in zip(system.equipment, kins):
                parts.append(e.wrench(p_dyn[o:o + e.nx], kin, gravity=g).to_vector())
                o += e.nx
            W = ca.vertcat(*parts)
        wr = site_wrenches(sites, W) if sites else None
        f = K.rnea(primary, q, v, a, wrenches=wr, return_base_force=True)[1]
    return f[3:6], f[0:3]


@dataclass(frozen=True, eq=False)
class GroundContact(PathConstraint):
    """Ground contact of a foot-fixed body (see the module docstring).

    ``friction``: the coefficient ``μ`` of the friction pyramid; ``min_normal``:
    the least normal force (N); ``cop_margin``: how far inside heel and toe
    the centre of pressure must stay (m); ``heel``, ``toe``: the support's sites.
    """

    friction: float = 0.8
    min_normal: float = 0.0
    cop_margin: float = 0.0
    heel: str = "heel"
    toe: str = "toe"
    label: str = "ground"
    times = None

    def expression(self, ctx: PathContext) -> ca.SX:
        F, M = base_force(ctx.system, ctx.coupling, ctx.q, ctx.v, ctx.a, ctx.p_dyn)
        x_h, x_t, y_f = foot_support(ctx.system.primary, self.heel, self.toe)
        d, mu = self.cop_margin, self.friction
        about_floor = M[2] + y_f * F[0]
        return ca.vertcat(F[1], mu * F[1] - F[0], mu * F[1] + F[0],
                          about_floor - (x_h + d) * F[1], (x_t - d) * F[1] - about_floor)

    def bounds(self):
        return np.r_[self.min_normal, np.zeros(4)], np.full(5, np.inf)

    def problems(self, problem) -> list[str]:
        where = f"constraints.{self.label}"
        out = []
        if not (np.isfinite(self.friction) and self.friction > 0):
            out.append(f"{where}.friction: must be a finite number > 0, got {self.friction}")
        if not (np.isfinite(self.min_normal) and self.min_normal >= 0):
            out.append(f"{where}.min_normal: must be a finite number >= 0 (N), got {self.min_normal}")
        if not (np.isfinite(self.cop_margin) and self.cop_margin >= 0):
            out.append(f"{where}.cop_margin: must be a finite number >= 0 (m), got {self.cop_margin}")
        out += foot_fixed_problems(problem.system.primary, self.heel, self.toe, where)
        if not out:
            x_h, x_t, _ = foot_support(problem.system.primary, self.heel, self.toe)
            if 2 * self.cop_margin >= x_t - x_h:
                out.append(f"{where}.cop_margin: {self.cop_margin} m leaves no support between heel and toe")
        return out


def ground_reaction(system: System, traj, *, heel: str = "heel", toe: str = "toe") -> dict[str, np.ndarray]:
    """The ground reaction along a trajectory of the assembled system (every coordinate's columns).

    Returns ``Fx, Fy, Fz`` (N, world axes), ``Mz`` (N·m, about the world
    origin) and ``cop_x`` (m, on the floor; NaN where ``Fy ≤ 0``), computed by
    RNEA on the whole system (equipment included), so it is the same for
    either coupling once the equipment's motion is known.
    """
    model = system.model
    n = model.nq
    q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    f = K.rnea(model, q, v, a, return_base_force=True)[1]
    fn = ca.Function("grf", [q, v, a], [f])
    names = system.coordinate_names
    Q = np.array([traj[c] for c in names])
    V = np.array([traj[c + "_dot"] for c in names])
    A = np.array([traj[c + "_ddot"] for c in names])
    Fm = np.asarray(fn.map(traj.time.size)(Q, V, A), float)
    _, _, y_f = foot_support(system.primary, heel, toe)
    Fx, Fy, Fz, Mz = Fm[3], Fm[4], Fm[5], Fm[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.where(Fy > 0, (Mz + y_f * Fx) / Fy, np.nan)
    return {"Fx": Fx, "Fy": Fy, "Fz": Fz, "Mz": Mz, "cop_x": cop}
