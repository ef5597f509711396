"""Forward kinematics: one pass over the tree, and the sites read from it.

:func:`forward_kinematics` walks the tree once and returns every body's pose,
spatial velocity and spatial acceleration (:class:`BodyKinematics`).  Sites
are points fixed on bodies, so all of them are read from that one pass
(:func:`sites_kinematics`); callers that need several sites, or the dynamics
and the sites together (:func:`equipoise.dynamics.kernel.forward_dynamics_kinematics`),
never walk the tree twice.  Notation follows Featherstone (2008): spatial
vectors ``[angular; linear]`` in body coordinates, transforms as poses ``(R, p)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.model.description import Joint, Model
from equipoise.dynamics.records import AttachmentKinematics
from equipoise.dynamics.spatial import ang, compose, cross_motion, lin, motion_to_child, rodrigues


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
        R = as_matrix(kin.R_WS)
        Rt = R.T
        w = ca.mtimes(Rt, as_column(kin.w_WS))
        v = ca.mtimes(Rt, as_column(kin.v_WS))
        alpha = ca.mtimes(Rt, as_column(kin.alpha_WS))
        acc = ca.mtimes(Rt, as_column(kin.a_WS))
        # spatial acceleration (body coordinates) = [alpha; a_point - w x v]
        return cls(R, as_column(kin.p_WS), ca.vertcat(w, v), ca.vertcat(alpha, acc - ca.cross(w, v)))


def as_column(x):
    """``x`` as a CasADi column (symbols pass through; numbers become a ``DM``)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, float).reshape(-1, 1))


def as_matrix(x):
    """``x`` as a CasADi matrix (symbols pass through; numbers become a ``DM``)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, float))


def joint_transform(joint: Joint, qi, *, p_PJ=None):
    """Pose ``(R_PC, p_PC)`` of the child body frame in the parent body frame.

    ``p_PJ`` replaces the joint's placement offset (a symbolic override, :meth:`Model.with_symbolic`).
    """
    R_PJ = ca.DM(joint.R_PJ)
    p_PJ = ca.DM(joint.p_PJ) if p_PJ is None else p_PJ
    if joint.kind == "revolute":
        return ca.mtimes(R_PJ, rodrigues(joint.axis, qi)), p_PJ
    if joint.kind == "prismatic":
        return R_PJ, p_PJ + ca.mtimes(R_PJ, ca.DM(joint.axis)) * qi
    return R_PJ, p_PJ


def motion_subspace(joint: Joint) -> ca.DM:
    """The joint's 6×1 motion subspace ``S`` in child coordinates."""
    a = joint.axis
    if joint.kind == "revolute":
        return ca.DM(np.r_[a, 0.0, 0.0, 0.0])
    return ca.DM(np.r_[0.0, 0.0, 0.0, a])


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
        R, p = joint_transform(joint, _qi(model, q, i), p_PJ=model.overrides.get(("p_PJ", joint.name)))
        if lam < 0:
            Rw, pw = compose(base.R_W0, base.p_W0, R, p)
            vp, ap = base.v0, base.a0
        else:
            Rw, pw = compose(R_WB[lam], p_WB[lam], R, p)
            vp, ap = vs[lam], as_[lam]
        vi = motion_to_child(R, p, vp)
        ai = motion_to_child(R, p, ap)
        if joint.nq:
            S = motion_subspace(joint)
            k = model.v_index[i]
            vJ = S * v[k]
            vi = vi + vJ
            ai = ai + S * a[k] + cross_motion(vi, vJ)
        R_WB.append(Rw), p_WB.append(pw), R_PB.append(R), p_PB.append(p)
        vs.append(vi), as_.append(ai)
    return BodyKinematics(R_WB, p_WB, R_PB, p_PB, vs, as_)


def point_kinematics(fk: BodyKinematics, i: int, p_B, R_B=None) -> AttachmentKinematics:
    """World kinematics of a point ``p_B`` (with frame ``R_B``) fixed on body ``i``."""
    R = fk.R_WB[i]
    p_B = ca.DM(np.asarray(p_B, float).reshape(3, 1))
    R_B = ca.DM.eye(3) if R_B is None else ca.DM(np.asarray(R_B, float))
    w, vO = ang(fk.v[i]), lin(fk.v[i])
    dw, aO = ang(fk.a[i]), lin(fk.a[i])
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


def sites_kinematics(model: Model, fk: BodyKinematics, sites: Sequence[str]) -> tuple[AttachmentKinematics, ...]:
    """Kinematics of the named sites (in order, repeats allowed), all read from the one forward pass ``fk``."""
    done: dict[str, AttachmentKinematics] = {}
    for name in sites:
        if name not in done:
            s = model.site(name)
            done[name] = point_kinematics(fk, model.body_index(s.body), s.p_BS, s.R_BS)
    return tuple(done[name] for name in sites)


def site_kinematics(model: Model, site: str, q, v=None, a=None, *, base: Base | None = None) -> AttachmentKinematics:
    """Pose, velocity and acceleration of one named site, in world (for several, :func:`sites_kinematics`)."""
    return sites_kinematics(model, forward_kinematics(model, q, v, a, base=base), (site,))[0]


def site_jacobian(model: Model, site: str, q):
    """The 6×nv site Jacobian ``[J_w; J_v]`` in world axes: ``[w_WS; v_WS] = J v``."""
    vsym = ca.SX.sym("v", model.nv) if not isinstance(q, ca.MX) else ca.MX.sym("v", model.nv)
    kin = site_kinematics(model, site, q, vsym)
    tw = ca.vertcat(kin.w_WS, kin.v_WS)
    if model.nv == 0:
        return ca.DM.zeros(6, 0)
    # The twist is linear in v; its Jacobian is exact and free of v.
    J = ca.jacobian(tw, vsym)
    zero = ca.DM.zeros(model.nv, 1) if isinstance(J, ca.SX) else ca.MX.zeros(model.nv, 1)
    return ca.substitute(J, vsym, zero)
