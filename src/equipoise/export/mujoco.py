"""Export an equipoise :class:`~equipoise.model.Model` to MuJoCo (MJCF).

The export exists for an *independent* cross-check: MuJoCo has its own
kinematics, its own composite-rigid-body mass matrix and its own recursive
Newton–Euler bias forces, so agreement with equipoise's Featherstone kernel
tests the kernel, the equipment subtrees and the monolithic assembly at once.

How the description maps onto MJCF
----------------------------------
* Every body becomes a ``<body>`` nested in its parent's, placed at the joint
  frame ``(p_PJ, R_PJ)``: at ``q = 0`` an equipoise child frame *is* its
  joint frame, and a MuJoCo body frame *is* its ``pos``/``quat``.
* A revolute joint becomes a ``hinge`` and a prismatic one a ``slide``, both
  at the body origin with the same ``axis`` (joint-frame = body-frame axes).
  A fixed joint is a body without a joint: MuJoCo welds it to its parent.
* ``<inertial pos=com mass fullinertia>``: ``fullinertia`` is ``I_c`` about
  the centre of mass in body axes, exactly equipoise's convention.
* A :class:`~equipoise.model.JointSpring` becomes ``stiffness``, ``damping``
  and ``springref`` (radians: the compiler is set to ``angle="radian"``).
* Gravity is the model's; every site is exported as a ``<site>``.
* There are no geoms, contacts are disabled, joint limits are not exported
  (equipoise does not enforce them in its dynamics), and the integrator and
  time step are options.

Mass and inertia floor
----------------------
MuJoCo rejects a moving body whose mass or any principal moment of inertia
is below ``mjMINVAL = 1e-15`` ("mass and inertia of moving bodies must be
larger than mjMINVAL"), and a ``fullinertia`` whose smallest eigenvalue is
below ``mjEPS = 1e-14``.  Equipoise allows point masses (``I_c = 0``),
massless intermediate bodies (the sliders of a
:class:`~equipoise.equipment.PointMassSpring`, the rod of an elastic
:class:`~equipoise.equipment.Pendulum`) and thin rods (``I_xx = 0``).  For
those bodies only, the mass and each principal moment below ``min_inertia``
are raised to it, and the inertia is written as ``diaginertia`` plus the
principal axes' ``quat`` (so the tighter ``fullinertia`` bound does not
apply); every other body keeps its exact ``fullinertia``, and the MJCF
carries a comment naming each body so changed.  The default floor is
``mjMINVAL`` itself, the least MuJoCo accepts.  Its effect is of the order
of the floor over the smallest inertia it is added to: measured ≤ 5e-12
relative in accelerations on the test models, whereas a floor of 1e-12
(as with ``fullinertia`` plus a margin) already changes them by ~1e-9
(``docs/validation-mujoco.md``).

State layout
------------
MuJoCo numbers joints in depth-first order of the body tree, equipoise in
the model's body order; an assembled :class:`~equipoise.system.assembly.System`
appends equipment bodies after the primary ones, so the two orders differ.
:func:`state_map` pairs the coordinates by joint name (and checks the joint
types) and converts ``[q; v]`` to and from ``qpos``/``qvel``.

Only the functions that need MuJoCo import it, so :func:`to_mjcf` works
without it.
"""

from __future__ import annotations

import time as _time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from equipoise.model.description import Model

MJ_MINVAL = 1e-15
"""MuJoCo's ``mjMINVAL``: the least mass or principal inertia of a moving body."""

MIN_INERTIA = MJ_MINVAL
"""Default floor for mass (kg) and principal moments of inertia (kg·m²): the least MuJoCo accepts."""

INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")

_JOINT_TYPE = {"revolute": "hinge", "prismatic": "slide"}


def _num(x) -> str:
    """A float as MJCF text, round-trip exact."""
    return repr(float(x))


def _nums(xs) -> str:
    return " ".join(_num(x) for x in np.asarray(xs, float).reshape(-1))


def quat_from_matrix(R) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method), ``w >= 0``."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    diag = np.diag(R)
    k = int(np.argmax([tr, *diag]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m])
        q = np.empty(4)
        q[0] = (R[m, j] - R[j, m]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + m] = (R[m, i] + R[i, m]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def principal_inertia(mass: float, I_c: np.ndarray, floor: float) -> tuple[float, np.ndarray, np.ndarray, bool]:
    """``(mass, moments, R_BI, changed)``: mass and principal moments raised to ``floor``.

    ``R_BI`` (a rotation, ``det = +1``) holds the principal axes in body axes:
    ``I_c = R_BI diag(moments) R_BIᵀ`` when nothing was raised.
    """
    I = np.asarray(I_c, float)
    ev, V = np.linalg.eigh(0.5 * (I + I.T))
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    changed = bool(mass < floor or np.any(ev < floor))
    return max(float(mass), floor), np.maximum(ev, floor), V, changed


def to_mjcf(model: Model, *, timestep: float = 1e-4, integrator: str = "RK4",
            min_inertia: float = MIN_INERTIA) -> str:
    """The MJCF text of ``model`` (see the module docstring for the mapping).

    ``timestep`` (s) and ``integrator`` (one of :data:`INTEGRATORS`) go into
    ``<option>``; ``min_inertia`` is the mass and inertia floor, which must be
    at least MuJoCo's ``mjMINVAL``.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got '{integrator}'")
    if not (np.isfinite(timestep) and timestep > 0):
        raise ValueError(f"timestep must be finite and > 0, got {timestep}")
    if not (np.isfinite(min_inertia) and min_inertia >= MJ_MINVAL):
        raise ValueError(f"min_inertia must be >= mjMINVAL = {MJ_MINVAL}, got {min_inertia}")
    if model.overrides:
        raise ValueError(f"model '{model.name}' has symbolic overrides {sorted(model.overrides)}; "
                         "export the numeric model")
    if any(b.name == "world" for b in model.bodies):
        raise ValueError(f"model '{model.name}': a body may not be named 'world' in MuJoCo")

    root = ET.Element("mujoco", model=model.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", fusestatic="false",
                  autolimits="false")
    opt = ET.SubElement(root, "option", timestep=_num(timestep), integrator=integrator,
                        gravity=_nums(model.gravity))
    ET.SubElement(opt, "flag", contact="disable", energy="enable")
    world = ET.SubElement(root, "worldbody")

    regularized: list[str] = []
    elements: list[ET.Element] = []
    for i, (body, joint) in enumerate(zip(model.bodies, model.joints)):
        lam = model.parent[i]
        parent = world if lam < 0 else elements[lam]
        el = ET.SubElement(parent, "body", name=body.name, pos=_nums(joint.p_PJ),
                           quat=_nums(quat_from_matrix(joint.R_PJ)))
        elements.append(el)
        mass, moments, R_BI, changed = principal_inertia(body.inertial.mass, body.inertial.I_c, min_inertia)
        if changed:
            # principal moments given directly: fullinertia would need eigenvalues >= mjEPS = 1e-14
            regularized.append(body.name)
            ET.SubElement(el, "inertial", pos=_nums(body.inertial.com), mass=_num(mass),
                          diaginertia=_nums(moments), quat=_nums(quat_from_matrix(R_BI)))
        else:
            I = body.inertial.I_c
            ET.SubElement(el, "inertial", pos=_nums(body.inertial.com), mass=_num(mass),
                          fullinertia=_nums([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        if joint.kind != "fixed":
            attrs = {"name": joint.name, "type": _JOINT_TYPE[joint.kind], "pos": "0 0 0",
                     "axis": _nums(joint.axis)}
            if joint.spring is not None:
                attrs.update(stiffness=_num(joint.spring.k), damping=_num(joint.spring.c),
                             springref=_num(joint.spring.q0))
            ET.SubElement(el, "joint", attrs)
    for s in model.sites:
        ET.SubElement(elements[model.body_index(s.body)], "site", name=s.name, pos=_nums(s.p_BS),
                      quat=_nums(quat_from_matrix(s.R_BS)))
    if regularized:
        root.insert(0, ET.Comment(f" mass and principal inertia raised to {min_inertia!r} on: "
                                  + ", ".join(regularized).replace("--", "- -") + " "))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def load(model: Model, *, timestep: float = 1e-4, integrator: str = "RK4", min_inertia: float = MIN_INERTIA):
    """The compiled ``mujoco.MjModel`` of ``model`` (options as for :func:`to_mjcf`)."""
    import mujoco

    text = to_mjcf(model, timestep=timestep, integrator=integrator, min_inertia=min_inertia)
    return mujoco.MjModel.from_xml_string(text)


@dataclass(frozen=True)
class StateMap:
    """Equipoise coordinate ``i`` is MuJoCo ``qpos[qpos_adr[i]]`` and ``qvel[dof_adr[i]]``."""

    coordinates: tuple[str, ...]
    kinds: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray

    @property
    def n(self) -> int:
        return len(self.coordinates)

    def to_mujoco(self, x) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` from an equipoise state ``x = [q; v]``."""
        x = np.asarray(x, float).reshape(-1)
        if x.size != 2 * self.n:
            raise ValueError(f"state has {x.size} entries, expected {2 * self.n}")
        qpos, qvel = np.empty(self.n), np.empty(self.n)
        qpos[self.qpos_adr] = x[: self.n]
        qvel[self.dof_adr] = x[self.n:]
        return qpos, qvel

    def from_mujoco(self, qpos, qvel) -> np.ndarray:
        """The equipoise state ``[q; v]`` from MuJoCo ``qpos`` and ``qvel``."""
        return np.concatenate([np.asarray(qpos, float)[self.qpos_adr], np.asarray(qvel, float)[self.dof_adr]])

    def forces_to_mujoco(self, tau) -> np.ndarray:
        """Generalized forces in equipoise order (``nv``) as a MuJoCo ``qfrc`` vector."""
        out = np.empty(self.n)
        out[self.dof_adr] = np.asarray(tau, float).reshape(self.n)
        return out

    def velocities_from_mujoco(self, qvel_like) -> np.ndarray:
        """A dof-space vector (``qvel``, ``qacc``, ``qfrc_*``) in equipoise order."""
        return np.asarray(qvel_like, float)[self.dof_adr]


def state_map(model: Model, mj_model) -> StateMap:
    """Pair equipoise coordinates with MuJoCo joints by name; check kinds and sizes."""
    import mujoco

    problems = []
    if mj_model.njnt != model.nq or mj_model.nq != model.nq or mj_model.nv != model.nv:
        problems.append(f"MuJoCo model has njnt={mj_model.njnt}, nq={mj_model.nq}, nv={mj_model.nv}; "
                        f"equipoise model has {model.nq} coordinates")
    qadr, dadr = [], []
    want = {"revolute": mujoco.mjtJoint.mjJNT_HINGE, "prismatic": mujoco.mjtJoint.mjJNT_SLIDE}
    for j in model.coordinate_joints:
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j.name)
        if jid < 0:
            problems.append(f"joint '{j.name}': not in the MuJoCo model")
            continue
        if mj_model.jnt_type[jid] != want[j.kind]:
            problems.append(f"joint '{j.name}': {j.kind} in equipoise, MuJoCo type {int(mj_model.jnt_type[jid])}")
        qadr.append(int(mj_model.jnt_qposadr[jid]))
        dadr.append(int(mj_model.jnt_dofadr[jid]))
    if problems:
        raise ValueError("state_map: " + "; ".join(problems))
    return StateMap(model.coordinate_names, tuple(j.kind for j in model.coordinate_joints),
                    np.array(qadr, int), np.array(dadr, int))


def subtree_wrench(mj_model, mj_data, bodies: Sequence[str], point_W) -> np.ndarray:
    """The wrench the subtrees rooted at ``bodies`` exert on their parents, ``[f_W; n_W]`` about ``point_W``.

    From MuJoCo's ``cfrc_int`` (call ``mj_forward`` and ``mj_rnePostConstraint``
    first): the spatial force a parent exerts on the subtree, world axes, about
    the centre of mass of the kinematic tree's root.  The reaction, with its
    moment moved to ``point_W``, is what the subtree exerts on its parent, in
    the layout of :class:`equipoise.dynamics.records.Wrench` (``Fx Fy Fz Mx My Mz``).
    """
    import mujoco

    p = np.asarray(point_W, float).reshape(3)
    out = np.zeros(6)
    for name in bodies:
        b = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise KeyError(f"no body '{name}' in the MuJoCo model")
        c = np.asarray(mj_data.subtree_com[mj_model.body_rootid[b]])
        n_C, f = -np.asarray(mj_data.cfrc_int[b][:3]), -np.asarray(mj_data.cfrc_int[b][3:])
        out += np.concatenate([f, n_C + np.cross(c - p, f)])
    return out


def simulate_mujoco(mj_model, smap: StateMap, x0, *, t_end: float, dt: float, tau=None):
    """Run ``mj_model`` from the equipoise state ``x0`` and sample it every ``dt``.

    The step and integrator are the model's (``mj_model.opt``); ``dt`` must be a
    whole multiple of the step.  ``tau`` is a constant generalized force in
    equipoise coordinate order (applied as ``qfrc_applied``; zeros by
    default).  The run is one ``mujoco.rollout`` call.  Returns a
    :class:`~equipoise.results.Trajectory` with columns ``c`` and ``c_dot``
    for each coordinate ``c``.
    """
    import mujoco
    from mujoco import rollout

    from equipoise.results.trajectory import Trajectory
    from equipoise.integrate.time_grid import time_grid

    t = time_grid(t_end, dt)
    h = float(mj_model.opt.timestep)
    every = int(round(dt / h))
    if every < 1 or abs(every * h - dt) > 1e-9 * dt:
        raise ValueError(f"dt = {dt} is not a whole multiple of the MuJoCo step {h}")
    d = mujoco.MjData(mj_model)
    d.qpos[:], d.qvel[:] = smap.to_mujoco(x0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, d, state0, spec)
    qfrc = smap.forces_to_mujoco(np.zeros(smap.n) if tau is None else tau)
    nstep = every * (t.size - 1)
    wall = _time.perf_counter()
    states, _ = rollout.rollout(mj_model, d, state0[None, :], qfrc[None, None, :],
                                control_spec=mujoco.mjtState.mjSTATE_QFRC_APPLIED, nstep=nstep)
    wall = _time.perf_counter() - wall
    # mjSTATE_FULLPHYSICS starts with time (1), qpos (nq), qvel (nv)
    S = np.vstack([state0, states[0, every - 1::every]])
    nq, nv = mj_model.nq, mj_model.nv
    X = np.column_stack([smap.from_mujoco(row[1:1 + nq], row[1 + nq:1 + nq + nv]) for row in S])
    if not np.all(np.isfinite(X)):
        raise FloatingPointError("MuJoCo simulation produced non-finite states")
    cols, units = {}, {}
    for i, (c, kind) in enumerate(zip(smap.coordinates, smap.kinds)):
        u = ("rad", "rad/s") if kind == "revolute" else ("m", "m/s")
        cols[c], cols[c + "_dot"] = X[i], X[smap.n + i]
        units[c], units[c + "_dot"] = u
    integrator = mujoco.mjtIntegrator(mj_model.opt.integrator).name
    meta = {"engine": f"mujoco {mujoco.__version__}",
            "options": {"t_end": t_end, "dt": dt, "timestep": h, "integrator": integrator,
                        "tau": np.asarray(qfrc[smap.dof_adr]).tolist()},
            "solver": {"steps": nstep, "wall_time_s": wall}}
    return Trajectory(t, cols, units, meta)
