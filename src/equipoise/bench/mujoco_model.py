"""The benchmark's MuJoCo model of an equipoise tree, set up for speed, with the state maps.

A minimal MJCF writer for revolute/prismatic trees (the thesis model),
until :mod:`equipoise.export.mujoco` is on main; it then only sets the
options.  Mapping: one nested ``<body>`` per body at its joint frame, a
``hinge``/``slide`` at the body origin with the same axis, ``<inertial>``
with the body's mass, centre of mass and principal inertia, joint springs
as ``stiffness``/``damping``/``springref``.  MuJoCo refuses a moving body
whose mass or principal inertia is below ``mjMINVAL`` (1e-15), so a point
mass (the SMD) gets that floor on its moments; the effect is ~1e-15 relative.

Options for the benchmark: ``integrator=RK4``, the time step, contacts and
constraints disabled, energy computation off (its default): MuJoCo does
the least it can for these dynamics.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..model.description import Model

MJ_MINVAL = 1e-15
_KIND = {"revolute": "hinge", "prismatic": "slide"}


def _nums(x) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(x, float).reshape(-1))


def _quat(R) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(R, float)).as_quat()
    return np.array([w, x, y, z])


def mjcf(model: Model, *, timestep: float) -> str:
    root = ET.Element("mujoco", model=model.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="false")
    opt = ET.SubElement(root, "option", timestep=repr(float(timestep)), integrator="RK4", gravity=_nums(model.gravity))
    ET.SubElement(opt, "flag", contact="disable", constraint="disable", energy="disable")
    parents = {-1: ET.SubElement(root, "worldbody")}
    for i, (body, joint) in enumerate(zip(model.bodies, model.joints)):
        el = ET.SubElement(parents[model.parent[i]], "body", name=body.name, pos=_nums(joint.p_PJ),
                           quat=_nums(_quat(joint.R_PJ)))
        parents[i] = el
        ev, V = np.linalg.eigh(0.5 * (body.inertial.I_c + body.inertial.I_c.T))
        if np.linalg.det(V) < 0:
            V[:, 0] = -V[:, 0]
        ET.SubElement(el, "inertial", pos=_nums(body.inertial.com), mass=repr(max(body.inertial.mass, MJ_MINVAL)),
                      diaginertia=_nums(np.maximum(ev, MJ_MINVAL)), quat=_nums(_quat(V)))
        if joint.kind == "fixed":
            continue
        if joint.kind not in _KIND:
            raise ValueError(f"joint '{joint.name}': kind '{joint.kind}' has no MuJoCo counterpart here")
        attrs = {"name": joint.name, "type": _KIND[joint.kind], "pos": "0 0 0", "axis": _nums(joint.axis)}
        if joint.spring is not None:
            attrs.update(stiffness=repr(joint.spring.k), damping=repr(joint.spring.c), springref=repr(joint.spring.q0))
        ET.SubElement(el, "joint", attrs)
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, eq=False)
class MujocoModel:
    """A compiled ``MjModel`` and the maps between equipoise ``x = [q; v]`` and MuJoCo's full state."""

    model: object
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    note: str

    def initial_state(self, data, x0) -> np.ndarray:
        """MuJoCo's full physics state for equipoise ``x0`` (time 0)."""
        import mujoco

        n = self.qpos_adr.size
        x0 = np.asarray(x0, float).reshape(2 * n)
        mujoco.mj_resetData(self.model, data)
        data.qpos[self.qpos_adr], data.qvel[self.dof_adr] = x0[:n], x0[n:]
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        out = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, out, spec)
        return out

    def state_from_full(self, row) -> np.ndarray:
        """Equipoise ``[q; v]`` from one full-physics state (time, qpos, qvel, ...)."""
        m = self.model
        row = np.asarray(row, float)
        return np.concatenate([row[1:1 + m.nq][self.qpos_adr], row[1 + m.nq:1 + m.nq + m.nv][self.dof_adr]])


def mujoco_thesis_model(model: Model, *, timestep: float) -> MujocoModel:
    import mujoco

    m = mujoco.MjModel.from_xml_string(mjcf(model, timestep=timestep))
    qadr, dadr = [], []
    for j in model.coordinate_joints:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        if jid < 0:
            raise ValueError(f"joint '{j.name}' is missing from the MuJoCo model")
        qadr.append(int(m.jnt_qposadr[jid]))
        dadr.append(int(m.jnt_dofadr[jid]))
    note = (f"RK4, timestep {timestep:g}, contacts/constraints disabled, energy off; point masses' moments raised "
            f"to mjMINVAL = {MJ_MINVAL:g}")
    return MujocoModel(m, np.array(qadr), np.array(dadr), note)
