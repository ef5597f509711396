"""The dynamics kernel: recursive O(N) algorithms over a :class:`Model`.

Every function takes the model and CasADi column vectors (``SX`` or ``MX``,
or ``DM`` for a one-off numeric evaluation) and returns expressions; compiled
``casadi.Function``s are made from them in :mod:`equipoise.dynamics.functions`.
Algorithms and notation follow Featherstone, *Rigid Body Dynamics Algorithms*
(2008): spatial vectors ``[angular; linear]`` in body coordinates.

The tree's base may move (``base``): that is how equipment, a small tree
whose base is its attachment site, is driven by the body's kinematics.  For
a primary system the base is the world at rest.

External wrenches are given per site, in world axes, with the moment about
the site point (:class:`equipoise.dynamics.records.Wrench`).

The forward pass and the sites live in :mod:`equipoise.dynamics.kinematics`;
they are re-exported here, so that ``kernel`` is the one module to call.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping, NamedTuple

import casadi as ca
import numpy as np

from equipoise.model.description import JointSpring, Model
from equipoise.dynamics.kinematics import (Base, BodyKinematics, as_column, forward_kinematics, joint_transform,
                                           motion_subspace, point_kinematics, site_jacobian, site_kinematics,
                                           sites_kinematics)
from equipoise.dynamics.records import Wrench
from equipoise.dynamics.spatial import (cross_force, cross_motion, force_to_parent, inertia_to_parent,
                                        motion_to_child, spatial_inertia)

__all__ = ["Base", "BodyKinematics", "aba", "crba", "dissipated_power", "forward_dynamics",
           "forward_dynamics_base_force", "forward_dynamics_kinematics", "forward_kinematics", "inverse_dynamics",
           "joint_transform", "kinetic_energy", "motion_subspace", "passive_forces", "point_kinematics",
           "potential_energy", "rnea", "site_jacobian", "site_kinematics", "sites_kinematics"]


def _body_inertia(model: Model, i: int):
    """Spatial inertia of body ``i``; a symbolic mass override replaces the mass only (com and I_c stay)."""
    b = model.bodies[i].inertial
    m = model.overrides.get(("mass", model.bodies[i].name))
    if m is None:
        return ca.DM(spatial_inertia(b.mass, b.com, b.I_c))
    # the spatial inertia is affine in the mass at fixed com and I_c
    return ca.DM(spatial_inertia(1.0, b.com, np.zeros((3, 3)))) * m + ca.DM(spatial_inertia(0.0, b.com, b.I_c))


def _mass(model: Model, i: int):
    return model.overrides.get(("mass", model.bodies[i].name), model.bodies[i].inertial.mass)


def _spring(model: Model, i: int) -> JointSpring | None:
    """The spring-damper of joint ``i`` with symbolic overrides applied, or ``None`` without one."""
    j = model.joints[i]
    k = model.overrides.get(("k", j.name))
    c = model.overrides.get(("c", j.name))
    q0 = model.overrides.get(("q0", j.name))
    if j.spring is None and k is None and c is None:
        return None
    spring = j.spring or JointSpring()
    return replace(spring, k=spring.k if k is None else k, c=spring.c if c is None else c,
                   q0=spring.q0 if q0 is None else q0)


def _site_forces_in_bodies(model: Model, fk: BodyKinematics, wrenches: Mapping[str, Wrench] | None):
    """External spatial forces per body (body coordinates, about the body origin)."""
    f_ext = [None] * model.nbodies
    for name, w in (wrenches or {}).items():
        s = model.site(name)
        i = model.body_index(s.body)
        Rt = fk.R_WB[i].T
        fB = ca.mtimes(Rt, as_column(w.f_W))
        p = ca.DM(s.p_BS.reshape(3, 1))
        nB = ca.mtimes(Rt, as_column(w.n_W)) + ca.cross(p, fB)
        fi = ca.vertcat(nB, fB)
        f_ext[i] = fi if f_ext[i] is None else f_ext[i] + fi
    return f_ext


def _gravity_base(model: Model, base: Base) -> Base:
    """The base with gravity folded into its acceleration (a fictitious upward acceleration)."""
    g0 = ca.mtimes(base.R_W0.T, ca.DM(model.gravity.reshape(3, 1)))
    return Base(base.R_W0, base.p_W0, base.v0, base.a0 - ca.vertcat(ca.DM.zeros(3, 1), g0))


def _without_gravity(model: Model, fk: BodyKinematics, i: int, a_i):
    """Body ``i``'s spatial acceleration ``a_i`` computed on a gravity base, with gravity taken out again.

    The base's fictitious acceleration ``[0; -g]`` reaches body ``i`` as
    ``[0; -R_WBᵀ g]`` (a pure translation has no moment term), so adding
    ``[0; R_WBᵀ g]`` back gives the true acceleration.
    """
    g_B = ca.mtimes(fk.R_WB[i].T, ca.DM(model.gravity.reshape(3, 1)))
    return a_i + ca.vertcat(ca.DM.zeros(3, 1), g_B)


def rnea(model: Model, q, v, a, *, wrenches: Mapping[str, Wrench] | None = None,
         base: Base | None = None, gravity: bool = True, return_base_force: bool = False):
    """Recursive Newton–Euler inverse dynamics.

    Returns the generalized forces ``tau`` (nv×1) with ``M a + h = tau + Q_ext``,
    where ``Q_ext`` are the external site wrenches mapped through the site
    Jacobians.  Passive joint springs and dampers are *not* included (see
    :func:`passive_forces`).  With ``return_base_force`` also returns the
    spatial force that the base exerts on the tree, in base coordinates about
    the base origin.
    """
    base = base or Base.world()
    base_g = _gravity_base(model, base) if gravity else base
    fk = forward_kinematics(model, q, v, a, base=base_g)
    tau_v, f_base = _rnea_backward(model, fk, _site_forces_in_bodies(model, fk, wrenches))
    return (tau_v, f_base) if return_base_force else tau_v


def _rnea_backward(model: Model, fk: BodyKinematics, f_ext):
    """RNEA's force pass over a forward pass ``fk`` (gravity folded into its accelerations): ``(tau, f_base)``."""
    f = []
    for i in range(model.nbodies):
        I = _body_inertia(model, i)
        fi = ca.mtimes(I, fk.a[i]) + cross_force(fk.v[i], ca.mtimes(I, fk.v[i]))
        if f_ext[i] is not None:
            fi = fi - f_ext[i]
        f.append(fi)
    tau = [None] * model.nv
    f_base = ca.DM.zeros(6, 1)
    for i in reversed(range(model.nbodies)):
        joint = model.joints[i]
        if joint.nq:
            tau[model.v_index[i]] = ca.dot(motion_subspace(joint), f[i])
        lam = model.parent[i]
        fp = force_to_parent(fk.R_PB[i], fk.p_PB[i], f[i])
        if lam >= 0:
            f[lam] = f[lam] + fp
        else:
            f_base = f_base + fp
    return (ca.vertcat(*tau) if model.nv else ca.DM.zeros(0, 1)), f_base


def passive_forces(model: Model, q, v):
    """Generalized forces of the joint springs and dampers, ``-k (q - q0) - c v``."""
    out = []
    for i, j in enumerate(model.joints):
        if not j.nq:
            continue
        k = model.v_index[i]
        spring = _spring(model, i)
        if spring is None:
            out.append(0 * q[k])
        else:
            out.append(-spring.k * (q[k] - spring.q0) - spring.c * v[k])
    return ca.vertcat(*out) if out else ca.DM.zeros(0, 1)


def crba(model: Model, q):
    """Composite-rigid-body mass matrix ``M(q)`` (nv×nv, symmetric)."""
    fk = forward_kinematics(model, q)
    IC = [_body_inertia(model, i) for i in range(model.nbodies)]
    n = model.nv
    M = [[0] * n for _ in range(n)]
    for i in reversed(range(model.nbodies)):
        lam = model.parent[i]
        if lam >= 0:
            IC[lam] = IC[lam] + inertia_to_parent(fk.R_PB[i], fk.p_PB[i], IC[i])
        if not model.joints[i].nq:
            continue
        ki = model.v_index[i]
        F = ca.mtimes(IC[i], motion_subspace(model.joints[i]))
        M[ki][ki] = ca.dot(motion_subspace(model.joints[i]), F)
        j = i
        while model.parent[j] >= 0:
            F = force_to_parent(fk.R_PB[j], fk.p_PB[j], F)
            j = model.parent[j]
            if model.joints[j].nq:
                kj = model.v_index[j]
                M[ki][kj] = M[kj][ki] = ca.dot(motion_subspace(model.joints[j]), F)
    if n == 0:
        return ca.DM.zeros(0, 0)
    return ca.vertcat(*[ca.horzcat(*row) for row in M])


class _ABAPass(NamedTuple):
    """What one ABA pass leaves: ``qdd``, the bodies' kinematics on the base it ran on, their external forces.

    With gravity, the base is the gravity base, so ``fk.a`` has gravity folded in (as in RNEA).
    """

    qdd: object
    fk: BodyKinematics
    f_ext: list


def _aba(model: Model, q, v, tau, wrenches, base: Base | None, gravity: bool) -> _ABAPass:
    """Articulated-body algorithm (Featherstone 2008, Table 7.1), in three passes over the tree."""
    base = base or Base.world()
    base_g = _gravity_base(model, base) if gravity else base
    fk = forward_kinematics(model, q, v, base=base_g)
    f_ext = _site_forces_in_bodies(model, fk, wrenches)
    nb = model.nbodies
    IA, pA, c = [], [], []
    for i in range(nb):
        I = _body_inertia(model, i)
        IA.append(I)
        p = cross_force(fk.v[i], ca.mtimes(I, fk.v[i]))
        if f_ext[i] is not None:
            p = p - f_ext[i]
        pA.append(p)
        j = model.joints[i]
        if j.nq:
            c.append(cross_motion(fk.v[i], motion_subspace(j) * v[model.v_index[i]]))
        else:
            c.append(ca.DM.zeros(6, 1))
    U, d, u = [None] * nb, [None] * nb, [None] * nb
    for i in reversed(range(nb)):
        j = model.joints[i]
        if j.nq:
            S = motion_subspace(j)
            U[i] = ca.mtimes(IA[i], S)
            d[i] = ca.dot(S, U[i])
            u[i] = tau[model.v_index[i]] - ca.dot(S, pA[i])
            Ia = IA[i] - ca.mtimes(U[i], U[i].T) / d[i]
            pa = pA[i] + ca.mtimes(Ia, c[i]) + U[i] * (u[i] / d[i])
        else:
            Ia = IA[i]
            pa = pA[i] + ca.mtimes(Ia, c[i])
        lam = model.parent[i]
        if lam >= 0:
            IA[lam] = IA[lam] + inertia_to_parent(fk.R_PB[i], fk.p_PB[i], Ia)
            pA[lam] = pA[lam] + force_to_parent(fk.R_PB[i], fk.p_PB[i], pa)
    acc = [None] * nb
    qdd = [None] * model.nv
    for i in range(nb):
        lam = model.parent[i]
        ap = base_g.a0 if lam < 0 else acc[lam]
        ai = motion_to_child(fk.R_PB[i], fk.p_PB[i], ap) + c[i]
        j = model.joints[i]
        if j.nq:
            k = model.v_index[i]
            qdd[k] = (u[i] - ca.dot(U[i], ai)) / d[i]
            ai = ai + motion_subspace(j) * qdd[k]
        acc[i] = ai
    return _ABAPass(ca.vertcat(*qdd) if model.nv else ca.DM.zeros(0, 1), replace(fk, a=acc), f_ext)


def aba(model: Model, q, v, tau, *, wrenches: Mapping[str, Wrench] | None = None,
        base: Base | None = None, gravity: bool = True):
    """Articulated-body forward dynamics: the accelerations ``a`` for forces ``tau``.

    ``tau`` is the total applied generalized force; add :func:`passive_forces`
    for joint springs (as :func:`forward_dynamics` does).
    """
    return _aba(model, q, v, tau, wrenches, base, gravity).qdd


def forward_dynamics(model: Model, q, v, tau, *, wrenches: Mapping[str, Wrench] | None = None,
                     base: Base | None = None):
    """Accelerations under actuator forces ``tau``, joint springs/dampers, gravity and wrenches."""
    return aba(model, q, v, tau + passive_forces(model, q, v), wrenches=wrenches, base=base)


def forward_dynamics_kinematics(model: Model, q, v, tau, *, wrenches: Mapping[str, Wrench] | None = None,
                                base: Base | None = None) -> tuple[object, BodyKinematics]:
    """:func:`forward_dynamics` and the bodies' kinematics at those accelerations, from ABA's one pass.

    The :class:`BodyKinematics` holds the poses, velocities and true spatial
    accelerations (gravity not included) that ABA computed on its way; read
    sites from it with :func:`sites_kinematics` instead of walking the tree again.
    """
    qdd, fk, _ = _aba(model, q, v, tau + passive_forces(model, q, v), wrenches, base, True)
    return qdd, replace(fk, a=[_without_gravity(model, fk, i, a_i) for i, a_i in enumerate(fk.a)])


def forward_dynamics_base_force(model: Model, q, v, tau, *, base: Base,
                                wrenches: Mapping[str, Wrench] | None = None) -> tuple[object, object]:
    """:func:`forward_dynamics` and the spatial force the moving ``base`` exerts on the tree, from one pass.

    The force is what :func:`rnea` returns with ``return_base_force`` at the
    accelerations found (base coordinates, about the base origin), computed by
    RNEA's force pass over ABA's own bodies instead of a second walk down the tree.
    """
    qdd, fk, f_ext = _aba(model, q, v, tau + passive_forces(model, q, v), wrenches, base, True)
    return qdd, _rnea_backward(model, fk, f_ext)[1]


def inverse_dynamics(model: Model, q, v, a, *, wrenches: Mapping[str, Wrench] | None = None,
                     base: Base | None = None):
    """Actuator forces for accelerations ``a``, accounting for joint springs/dampers."""
    return rnea(model, q, v, a, wrenches=wrenches, base=base) - passive_forces(model, q, v)


def kinetic_energy(model: Model, q, v, *, base: Base | None = None):
    """Kinetic energy (J), absolute: the base's own motion included."""
    fk = forward_kinematics(model, q, v, base=base)
    T = 0
    for i in range(model.nbodies):
        T = T + 0.5 * ca.dot(fk.v[i], ca.mtimes(_body_inertia(model, i), fk.v[i]))
    return T


def potential_energy(model: Model, q, *, base: Base | None = None):
    """Gravitational plus joint-spring potential energy (J), zero at world origin / spring rest."""
    fk = forward_kinematics(model, q, base=base)
    g = ca.DM(model.gravity.reshape(3, 1))
    V = 0
    for i, b in enumerate(model.bodies):
        p_com = fk.p_WB[i] + ca.mtimes(fk.R_WB[i], ca.DM(b.inertial.com.reshape(3, 1)))
        V = V - _mass(model, i) * ca.dot(g, p_com)
    for i, j in enumerate(model.joints):
        spring = _spring(model, i) if j.nq else None
        if spring is not None:
            V = V + 0.5 * spring.k * (q[model.v_index[i]] - spring.q0) ** 2
    return V


def dissipated_power(model: Model, v):
    """Power dissipated by the joint dampers, ``Σ c v²`` (W, ≥ 0)."""
    P = 0
    for i, j in enumerate(model.joints):
        spring = _spring(model, i) if j.nq else None
        if spring is not None:
            P = P + spring.c * v[model.v_index[i]] ** 2
    return P
