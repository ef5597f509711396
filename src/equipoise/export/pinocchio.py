"""An equipoise :class:`~equipoise.model.Model` as a Pinocchio ``Model``.

The export serves independent cross-checks of the kernel (mass matrix, RNEA,
ABA, site Jacobians and kinematics) against Pinocchio's own algorithms.

Mapping
-------
* A revolute (prismatic) joint becomes a ``JointModelRevoluteUnaligned``
  (``JointModelPrismaticUnaligned``) about (along) the same unit axis; its
  placement in the parent joint frame is the joint's ``(R_PJ, p_PJ)``
  composed with the pose of the parent body in the frame of its moving
  joint.  Both libraries move the child frame as ``R_PJ · Rot(axis, q)``
  resp. ``p_PJ + R_PJ axis q``, so the Pinocchio joint frame *is* the
  equipoise child body frame.
* A fixed joint adds no Pinocchio joint: its body's inertia is appended to
  the nearest moving ancestor joint (``appendBodyToJoint`` at the composed
  placement) and the joint is kept as a ``FIXED_JOINT`` frame.
* Every body is a ``BODY`` frame and every site an ``OP_FRAME`` (looked up
  by name in :attr:`PinocchioExport.body_frames` and ``site_frames``).
* Gravity is copied.  Optionally (``free_base=True``) the tree hangs from a
  free-flyer joint, so that equipoise's moving base can be checked too.

Joints are added depth first (Pinocchio's sparse algorithms need each
subtree's velocities contiguous), so the Pinocchio order may differ from
equipoise's; coordinates are matched by joint name: :attr:`PinocchioExport.q_index`
gives the Pinocchio ``q`` (= ``v``) index of every equipoise coordinate.
Pinocchio is imported only when :func:`to_pinocchio` is called.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from equipoise.model.description import Model
from equipoise.dynamics.records import Wrench
from equipoise.errors import PeerUnavailableError

FREE_BASE_JOINT = "free_base"


class PinocchioUnavailableError(PeerUnavailableError):
    """Pinocchio (PyPI package ``pin``) is not installed."""


def _pin():
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise PinocchioUnavailableError(
            "the Pinocchio export needs the 'pin' package (pip install 'pin>=2.7')") from exc
    return pinocchio


@dataclass(frozen=True, eq=False)
class PinocchioExport:
    """A Pinocchio model built from an equipoise model, with the name maps.

    ``q_index[k]`` / ``v_index[k]``: Pinocchio ``q`` / ``v`` index of
    equipoise coordinate ``k``; ``joint_ids[name]``: Pinocchio joint id of
    each equipoise body (the moving joint that carries it, 0 for the world);
    ``body_frames`` and ``site_frames``: frame ids by equipoise name.
    """

    model: object
    source: Model
    q_index: np.ndarray
    v_index: np.ndarray
    joint_ids: dict
    body_frames: dict
    site_frames: dict
    free_base: bool

    def q_to_pin(self, q, q_base=None) -> np.ndarray:
        """Pinocchio configuration from equipoise ``q`` (and the free base's 7-vector, if any)."""
        out = np.zeros(self.model.nq)
        if self.free_base:
            out[:7] = np.array([0, 0, 0, 0, 0, 0, 1.0]) if q_base is None else np.asarray(q_base, float)
        out[self.q_index] = np.asarray(q, float).reshape(-1)
        return out

    def v_to_pin(self, v, v_base=None) -> np.ndarray:
        """Pinocchio velocity (or acceleration, or force) vector from equipoise order."""
        out = np.zeros(self.model.nv)
        if self.free_base and v_base is not None:
            out[:6] = np.asarray(v_base, float)
        out[self.v_index] = np.asarray(v, float).reshape(-1)
        return out

    def v_from_pin(self, v_pin) -> np.ndarray:
        """Equipoise-ordered entries of a Pinocchio ``v``-sized vector."""
        return np.asarray(v_pin, float).reshape(-1)[self.v_index]

    def fext(self, data, wrenches: Mapping[str, Wrench]) -> list:
        """Pinocchio's per-joint external forces for site wrenches ``{site: Wrench}``.

        A :class:`~equipoise.dynamics.records.Wrench` is world axes with the moment about
        the site point; Pinocchio wants each force in its joint's local frame,
        about the joint origin.  Needs ``forwardKinematics`` on ``data`` first.
        """
        pin = _pin()
        out = [pin.Force.Zero() for _ in range(self.model.njoints)]
        for name, w in wrenches.items():
            fid = self.site_frames[name]
            jid = self.model.frames[fid].parentJoint
            oMj = data.oMi[jid]
            p_WS = (oMj * self.model.frames[fid].placement).translation
            f_W = np.asarray(w.f_W, float).reshape(3)
            n_W = np.asarray(w.n_W, float).reshape(3) + np.cross(p_WS - oMj.translation, f_W)
            R = oMj.rotation
            out[jid] = out[jid] + pin.Force(R.T @ f_W, R.T @ n_W)
        return out


def depth_first_order(model: Model) -> list[int]:
    """Body indices in depth-first order (children in model order).

    Pinocchio's CRBA (and its other sparse algorithms) assume that every
    joint's subtree occupies a contiguous range of ``v``; equipoise only asks
    for a topological order, so the export adds joints depth first.
    """
    children: dict[int, list[int]] = {}
    for i, lam in enumerate(model.parent):
        children.setdefault(lam, []).append(i)
    order, stack = [], list(reversed(children.get(-1, [])))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(children.get(i, [])))
    return order


def to_pinocchio(model: Model, *, free_base: bool = False) -> PinocchioExport:
    """Build the Pinocchio model of ``model`` (see the module docstring for the mapping)."""
    if model.overrides:
        raise ValueError(f"model '{model.name}' has symbolic overrides {sorted(model.overrides)}; "
                         "export the numeric model")
    pin = _pin()
    names = {j.name for j in model.joints}
    for reserved in ("universe", FREE_BASE_JOINT) if free_base else ("universe",):
        if reserved in names:
            raise ValueError(f"model '{model.name}': joint name '{reserved}' is reserved by the Pinocchio export")
    pm = pin.Model()
    pm.name = model.name
    pm.gravity = pin.Motion(np.asarray(model.gravity, float), np.zeros(3))
    root_joint, root_frame = 0, 0
    if free_base:
        root_joint = pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), FREE_BASE_JOINT)
        root_frame = pm.addJointFrame(root_joint, 0)
    # support[i] = (pinocchio joint id, frame id, pose of body i in that joint frame)
    support: dict[int, tuple[int, int, object]] = {}
    joint_ids, body_frames = {}, {}
    for i in depth_first_order(model):
        body, joint, lam = model.bodies[i], model.joints[i], model.parent[i]
        jp, fp, X_p = (root_joint, root_frame, pin.SE3.Identity()) if lam < 0 else support[lam]
        X_PJ = X_p * pin.SE3(np.asarray(joint.R_PJ, float), np.asarray(joint.p_PJ, float))
        if joint.kind == "fixed":
            jid, X_JB = jp, X_PJ
            fid = pm.addFrame(pin.Frame(joint.name, jid, fp, X_JB, pin.FrameType.FIXED_JOINT))
        else:
            axis = np.asarray(joint.axis, float)
            jm = (pin.JointModelRevoluteUnaligned(axis) if joint.kind == "revolute"
                  else pin.JointModelPrismaticUnaligned(axis))
            jid, X_JB = pm.addJoint(jp, jm, X_PJ, joint.name), pin.SE3.Identity()
            fid = pm.addJointFrame(jid, fp)
        b = body.inertial
        pm.appendBodyToJoint(jid, pin.Inertia(b.mass, np.asarray(b.com, float), np.asarray(b.I_c, float)), X_JB)
        bf = pm.addBodyFrame(body.name, jid, X_JB, fid)
        support[i] = (jid, bf, X_JB)
        joint_ids[body.name], body_frames[body.name] = jid, bf
    site_frames = {}
    for s in model.sites:
        jid, bf, X_JB = support[model.body_index(s.body)]
        X_JS = X_JB * pin.SE3(np.asarray(s.R_BS, float), np.asarray(s.p_BS, float))
        site_frames[s.name] = pm.addFrame(pin.Frame(s.name, jid, bf, X_JS, pin.FrameType.OP_FRAME))
    ids = [pm.getJointId(j.name) for j in model.coordinate_joints]
    q_index = np.array([pm.idx_qs[k] for k in ids], dtype=int)
    v_index = np.array([pm.idx_vs[k] for k in ids], dtype=int)
    return PinocchioExport(pm, model, q_index, v_index, joint_ids, body_frames, site_frames, free_base)
