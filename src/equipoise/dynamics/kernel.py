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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import casadi as ca
import numpy as np

from equipoise.model.description import Joint, Model
from equipoise.dynamics.records import AttachmentKinematics, Wrench
import equipoise.dynamics.spatial as sp


@dataclass(frozen=True, eq=False)
class Base:
    """Motion of the tree's base frame 0.

    ``R_W0, p_W0``: pose in world; ``v0``: spatial velocity and ``a0``: spatial
    acceleration of frame 0, in frame-0 coordinates (no gravity folded in).
    """

    R_W0: object
    p_W0: object
    v0: object
    a0: object

    @classmethod
    def world(cls) -> "Base":
        z = ca.DM.zeros(6, 1)
        return cls(ca.DM.eye(3), ca.DM.zeros(3, 1), z, z)

    @classmethod
    def from_site(cls, kin: AttachmentKinematics) -> "Base":
        """The base frame moving as the attachment site does."""
        R = _col33(kin.R_WS)
        Rt = R.T
        w = ca.mtimes(Rt, _col(kin.w_WS))
        v = ca.mtimes(Rt, _col(kin.v_WS))
        alpha = ca.mtimes(Rt, _col(kin.alpha_WS))
        acc = ca.mtimes(Rt, _col(kin.a_WS))
        # spatial acceleration (body coordinates) = [alpha; a_point - w x v]
        return cls(R, _col(kin.p_WS), ca.vertcat(w, v), ca.vertcat(alpha, acc - ca.cross(w, v)))


def _col(x):
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, float).reshape(-1, 1))


def _col33(x):
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, float))


def joint_transform(joint: Joint, qi):
    """Pose ``(R_PC, p_PC)`` of the child body frame in the parent body frame."""
    R_PJ = ca.DM(joint.R_PJ)
    p_PJ = ca.DM(joint.p_PJ)
    if joint.kind == "revolute":
        return ca.mtimes(R_PJ, sp.rodrigues(joint.axis, qi)), p_PJ
    if joint.kind == "prismatic":
        return R_PJ, p_PJ + ca.mtimes(R_PJ, ca.DM(joint.axis)) * qi
    return R_PJ, p_PJ


def motion_subspace(joint: Joint) -> ca.DM:
    """The joint's 6×1 motion subspace ``S`` in child coordinates."""
    a = joint.axis
    if joint.kind == "revolute":
        return ca.DM(np.r_[a, 0.0, 0.0, 0.0])
    return ca.DM(np.r_[0.0, 0.0, 0.0, a])


def _body_inertia(model: Model, i: int):
    """Spatial inertia of body ``i``; a symbolic mass override replaces the mass only (com and I_c stay)."""
    b = model.bodies[i].inertial
    m = model.overrides.get(("mass", model.bodies[i].name))
    if m is None:
        return ca.DM(sp.spatial_inertia(b.mass, b.com, b.I_c))
    # the spatial inertia is affine in the mass at fixed com and I_c
    return ca.DM(sp.spatial_inertia(1.0, b.com, np.zeros((3, 3)))) * m + ca.DM(sp.spatial_inertia(0.0, b.com, b.I_c))


def _mass(model: Model, i: int):
    return model.overrides.get(("mass", model.bodies[i].name), model.bodies[i].inertial.mass)


def _spring(model: Model, i: int):
    """``(k, c, q0)`` of joint ``i`` (symbolic overrides applied), or ``None`` without a spring."""
    j = model.joints[i]
    k = model.overrides.get(("k", j.name))
    c = model.overrides.get(("c", j.name))
    if j.spring is None and k is None and c is None:
        return None
    base = j.spring
    return (base.k if k is None and base else (0.0 if k is None else k),
            base.c if c is None and base else (0.0 if c is None else c),
            base.q0 if base else 0.0)


def _qi(model, vec, i):
    k = model.v_index[i]
    return None if k < 0 else vec[k]


@dataclass(frozen=True, eq=False)
class BodyKinematics:
    """Per-body results of a forward pass, all lists indexed by body.

    ``R_WB, p_WB``: world pose; ``R_PB, p_PB``: pose in the parent;
    ``v``: spatial velocity; ``a``: spatial acceleration (gravity *not*
    included), both in body coordinates.
    """

    R_WB: list
    p_WB: list
    R_PB: list
    p_PB: list
    v: list
    a: list


def forward_kinematics(model: Model, q, v=None, a=None, *, base: Base | None = None) -> BodyKinematics:
    """Poses, spatial velocities and spatial accelerations of every body."""
    base = base or Base.world()
    zero = ca.DM.zeros(model.nv, 1)
    v = zero if v is None else v
    a = zero if a is None else a
    R_WB, p_WB, R_PB, p_PB, vs, as_ = [], [], [], [], [], []
    for i, joint in enumerate(model.joints):
        lam = model.parent[i]
        R, p = joint_transform(joint, _qi(model, q, i))
        if lam < 0:
            Rw, pw = sp.compose(base.R_W0, base.p_W0, R, p)
            vp, ap = base.v0, base.a0
        else:
            Rw, pw = sp.compose(R_WB[lam], p_WB[lam], R, p)
            vp, ap = vs[lam], as_[lam]
        vi = sp.motion_to_child(R, p, vp)
        ai = sp.motion_to_child(R, p, ap)
        if joint.nq:
            S = motion_subspace(joint)
            k = model.v_index[i]
            vJ = S * v[k]
            vi = vi + vJ
            ai = ai + S * a[k] + sp.cross_motion(vi, vJ)
        R_WB.append(Rw), p_WB.append(pw), R_PB.append(R), p_PB.append(p)
        vs.append(vi), as_.append(ai)
    return BodyKinematics(R_WB, p_WB, R_PB, p_PB, vs, as_)


def point_kinematics(fk: BodyKinematics, i: int, p_B, R_B=None) -> AttachmentKinematics:
    """World kinematics of a point ``p_B`` (with frame ``R_B``) fixed on body ``i``."""
    R = fk.R_WB[i]
    p_B = ca.DM(np.asarray(p_B, float).reshape(3, 1))
    R_B = ca.DM.eye(3) if R_B is None else ca.DM(np.asarray(R_B, float))
    w, vO = sp.ang(fk.v[i]), sp.lin(fk.v[i])
    dw, aO = sp.ang(fk.a[i]), sp.lin(fk.a[i])
    v_pt = vO + ca.cross(w, p_B)
    a_pt = aO + ca.cross(dw, p_B) + ca.cross(w, v_pt)
    return AttachmentKinematics(
        p_WS=fk.p_WB[i] + ca.mtimes(R, p_B),
        R_WS=ca.mtimes(R, R_B),
        v_WS=ca.mtimes(R, v_pt),
        w_WS=ca.mtimes(R, w),
        a_WS=ca.mtimes(R, a_pt),
        alpha_WS=ca.mtimes(R, dw),
    )


def site_kinematics(model: Model, site: str, q, v=None, a=None, *, base: Base | None = None) -> AttachmentKinematics:
    """Pose, velocity and acceleration of a named site, in world."""
    s = model.site(site)
    fk = forward_kinematics(model, q, v, a, base=base)
    return point_kinematics(fk, model.body_index(s.body), s.p_BS, s.R_BS)


def site_jacobian(model: Model, site: str, q):
    """The 6×nv site Jacobian ``[J_w; J_v]`` in world axes: ``[w_WS; v_WS] = J v``."""
    vsym = ca.SX.sym("v", model.nv) if not isinstance(q, ca.MX) else ca.MX.sym("v", model.nv)
    kin = site_kinematics(model, site, q, vsym)
    tw = ca.vertcat(kin.w_WS, kin.v_WS)
    if model.nv == 0:
        return ca.DM.zeros(6, 0)
    # The twist is linear in v; its Jacobian is exact and free of v.
    J = ca.jacobian(tw, vsym)
    return ca.substitute(J, vsym, ca.DM.zeros(model.nv, 1)) if isinstance(J, ca.SX) else ca.substitute(J, vsym, ca.MX.zeros(model.nv, 1))


def _site_forces_in_bodies(model: Model, fk: BodyKinematics, wrenches: Mapping[str, Wrench] | None):
    """External spatial forces per body (body coordinates, about the body origin)."""
    f_ext = [None] * model.nbodies
    for name, w in (wrenches or {}).items():
        s = model.site(name)
        i = model.body_index(s.body)
        Rt = fk.R_WB[i].T
        fB = ca.mtimes(Rt, _col(w.f_W))
        p = ca.DM(s.p_BS.reshape(3, 1))
        nB = ca.mtimes(Rt, _col(w.n_W)) + ca.cross(p, fB)
        fi = ca.vertcat(nB, fB)
        f_ext[i] = fi if f_ext[i] is None else f_ext[i] + fi
    return f_ext


def _gravity_base(model: Model, base: Base) -> Base:
    """The base with gravity folded into its acceleration (a fictitious upward acceleration)."""
    g0 = ca.mtimes(base.R_W0.T, ca.DM(model.gravity.reshape(3, 1)))
    return Base(base.R_W0, base.p_W0, base.v0, base.a0 - ca.vertcat(ca.DM.zeros(3, 1), g0))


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
    f_ext = _site_forces_in_bodies(model, fk, wrenches)
    f = []
    for i in range(model.nbodies):
        I = _body_inertia(model, i)
        fi = ca.mtimes(I, fk.a[i]) + sp.cross_force(fk.v[i], ca.mtimes(I, fk.v[i]))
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
        fp = sp.force_to_parent(fk.R_PB[i], fk.p_PB[i], f[i])
        if lam >= 0:
            f[lam] = f[lam] + fp
        else:
            f_base = f_base + fp
    tau_v = ca.vertcat(*tau) if model.nv else ca.DM.zeros(0, 1)
    return (tau_v, f_base) if return_base_force else tau_v


def passive_forces(model: Model, q, v):
    """Generalized forces of the joint springs and dampers, ``-k (q - q0) - c v``."""
    out = []
    for i, j in enumerate(model.joints):
        if not j.nq:
            continue
        k = model.v_index[i]
        sp_ = _spring(model, i)
        if sp_ is None:
            out.append(0 * q[k])
        else:
            out.append(-sp_[0] * (q[k] - sp_[2]) - sp_[1] * v[k])
    return ca.vertcat(*out) if out else ca.DM.zeros(0, 1)


def crba(model: Model, q):
    """Composite-rigid-body mass matrix ``M(q)`` (nv×nv, symmetric)."""
    fk = forward_kinematics(model, q)
    Ic = [_body_inertia(model, i) for i in range(model.nbodies)]
    X = [sp.X_child_from_parent(fk.R_PB[i], fk.p_PB[i]) for i in range(model.nbodies)]
    n = model.nv
    M = [[0] * n for _ in range(n)]
    for i in reversed(range(model.nbodies)):
        lam = model.parent[i]
        if lam >= 0:
            Ic[lam] = Ic[lam] + ca.mtimes([X[i].T, Ic[i], X[i]])
        if not model.joints[i].nq:
            continue
        ki = model.v_index[i]
        F = ca.mtimes(Ic[i], motion_subspace(model.joints[i]))
        M[ki][ki] = ca.dot(motion_subspace(model.joints[i]), F)
        j = i
        while model.parent[j] >= 0:
            F = ca.mtimes(X[j].T, F)
            j = model.parent[j]
            if model.joints[j].nq:
                kj = model.v_index[j]
                M[ki][kj] = M[kj][ki] = ca.dot(motion_subspace(model.joints[j]), F)
    if n == 0:
        return ca.DM.zeros(0, 0)
    return ca.vertcat(*[ca.horzcat(*row) for row in M])


def aba(model: Model, q, v, tau, *, wrenches: Mapping[str, Wrench] | None = None,
        base: Base | None = None, gravity: bool = True):
    """Articulated-body forward dynamics: the accelerations ``a`` for forces ``tau``.

    ``tau`` is the total applied generalized force; add :func:`passive_forces`
    for joint springs (as :func:`forward_dynamics` does).
    """
    base = base or Base.world()
    base_g = _gravity_base(model, base) if gravity else base
    fk = forward_kinematics(model, q, v, base=base_g)
    f_ext = _site_forces_in_bodies(model, fk, wrenches)
    nb = model.nbodies
    X = [sp.X_child_from_parent(fk.R_PB[i], fk.p_PB[i]) for i in range(nb)]
    IA, pA, c = [], [], []
    for i in range(nb):
        I = _body_inertia(model, i)
        IA.append(I)
        p = sp.cross_force(fk.v[i], ca.mtimes(I, fk.v[i]))
        if f_ext[i] is not None:
            p = p - f_ext[i]
        pA.append(p)
        j = model.joints[i]
        if j.nq:
            c.append(sp.cross_motion(fk.v[i], motion_subspace(j) * v[model.v_index[i]]))
        else:
            c.append(ca.DM.zeros(6, 1))
    U, D, u = [None] * nb, [None] * nb, [None] * nb
    for i in reversed(range(nb)):
        j = model.joints[i]
        if j.nq:
            S = motion_subspace(j)
            U[i] = ca.mtimes(IA[i], S)
            D[i] = ca.dot(S, U[i])
            u[i] = tau[model.v_index[i]] - ca.dot(S, pA[i])
            Ia = IA[i] - ca.mtimes(U[i], U[i].T) / D[i]
            pa = pA[i] + ca.mtimes(Ia, c[i]) + U[i] * (u[i] / D[i])
        else:
            Ia = IA[i]
            pa = pA[i] + ca.mtimes(Ia, c[i])
        lam = model.parent[i]
        if lam >= 0:
            IA[lam] = IA[lam] + ca.mtimes([X[i].T, Ia, X[i]])
            pA[lam] = pA[lam] + ca.mtimes(X[i].T, pa)
    acc = [None] * nb
    qdd = [None] * model.nv
    for i in range(nb):
        lam = model.parent[i]
        ap = base_g.a0 if lam < 0 else acc[lam]
        ai = ca.mtimes(X[i], ap) + c[i]
        j = model.joints[i]
        if j.nq:
            k = model.v_index[i]
            qdd[k] = (u[i] - ca.dot(U[i], ai)) / D[i]
            ai = ai + motion_subspace(j) * qdd[k]
        acc[i] = ai
    return ca.vertcat(*qdd) if model.nv else ca.DM.zeros(0, 1)


def forward_dynamics(model: Model, q, v, tau, *, wrenches: Mapping[str, Wrench] | None = None,
                     base: Base | None = None):
    """Accelerations under actuator forces ``tau``, joint springs/dampers, gravity and wrenches."""
    return aba(model, q, v, tau + passive_forces(model, q, v), wrenches=wrenches, base=base)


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
        sp_ = _spring(model, i) if j.nq else None
        if sp_ is not None:
            V = V + 0.5 * sp_[0] * (q[model.v_index[i]] - sp_[2]) ** 2
    return V


def dissipated_power(model: Model, v):
    """Power dissipated by the joint dampers, ``Σ c v²`` (W, ≥ 0)."""
    P = 0
    for i, j in enumerate(model.joints):
        sp_ = _spring(model, i) if j.nq else None
        if sp_ is not None:
            P = P + sp_[1] * v[model.v_index[i]] ** 2
    return P
