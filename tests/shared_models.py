"""Test models shared by the peer cross-checks (MuJoCo, OpenSim): a 3D arm that spares no special case, and one
item of each equipment type on it."""

from __future__ import annotations

import numpy as np

from equipoise.equipment.types import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper
from equipoise.model.description import Body, Inertial, Joint, JointSpring, Model, Site


def rot(axis, angle) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    Kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx


def inertia(principal, axis, angle) -> np.ndarray:
    R = rot(axis, angle)
    return R @ np.diag(principal) @ R.T


def spatial_arm() -> Model:
    """A 4-body 3D arm: tilted joint frames, axes off z, one prismatic joint, full inertias.

    Gravity is tilted too, so that no axis of the world is special.  Every
    link carries two sites with non-trivial placements and orientations.
    """
    bodies = (
        Body("base", Inertial(1.5, [0.2, 0.03, -0.02], inertia([0.02, 0.05, 0.06], [1, 2, 3], 0.4))),
        Body("upper", Inertial(1.1, [0.3, -0.02, 0.05], inertia([0.01, 0.04, 0.045], [0, 1, 1], 0.7))),
        Body("slider", Inertial(0.7, [0.1, 0.02, 0.0], inertia([0.004, 0.006, 0.008], [1, 0, 1], -0.3))),
        Body("fore", Inertial(0.6, [0.25, 0.01, -0.03], inertia([0.003, 0.02, 0.021], [3, -1, 2], 1.1))),
    )
    joints = (
        Joint("q_base", "revolute", None, "base", axis=[0, 0, 1], R_PJ=rot([1, 0, 0], 0.3)),
        Joint("q_upper", "revolute", "base", "upper", axis=[0.0, 0.6, 0.8], p_PJ=[0.4, 0.05, 0.0],
              R_PJ=rot([0, 0, 1], -0.5), spring=JointSpring(k=3.0, c=0.05, q0=0.2)),
        Joint("q_slide", "prismatic", "upper", "slider", axis=[1, 0, 0], p_PJ=[0.6, 0.0, 0.02],
              R_PJ=rot([0, 1, 0], 0.2), spring=JointSpring(k=150.0, c=1.5, q0=0.05)),
        Joint("q_fore", "revolute", "slider", "fore", axis=[1, 0, 0], p_PJ=[0.2, 0.0, 0.0],
              R_PJ=rot([1, 1, 0], 0.9)),
    )
    sites = (
        Site("s_base", "base", [0.35, 0.1, -0.05], rot([0, 1, 2], 0.6)),
        Site("s_upper", "upper", [0.5, -0.04, 0.06], rot([1, -1, 0], 1.0)),
        Site("s_upper2", "upper", [0.2, 0.05, -0.03], rot([0, 0, 1], 2.0)),
        Site("s_slider", "slider", [0.15, 0.03, 0.02], rot([2, 1, 0], -0.8)),
        Site("s_fore", "fore", [0.45, 0.0, 0.02], rot([1, 2, 2], 0.5)),
        Site("s_fore2", "fore", [0.3, -0.05, 0.0], rot([0, 1, 0], -1.2)),
    )
    return Model("spatial-arm", bodies, joints, sites, gravity=[1.0, -9.5, 2.0])


def every_equipment():
    """One item of each type (PointMassSpring in 2D and 3D, Pendulum rigid and elastic, a payload)."""
    return [
        SpringMassDamper("smd", "s_upper", mass=0.25, k=400.0, c=3.0, r0=0.05, axis=[0.3, 0.4, 0.866]),
        PointMassSpring("pms2", "s_slider", mass=0.15, k=[200.0, 300.0], c=[2.0, 3.0], dims=2,
                        rest=[0.05, -0.02, 0.01]),
        PointMassSpring("pms3", "s_fore", mass=0.1, k=[300.0, 250.0, 400.0], c=[1.0, 2.0, 3.0],
                        rest=[0.02, 0.03, -0.04]),
        Pendulum("pend", "s_base", mass=0.3, length=0.25, axis=[0, 1, 1], direction=[1, 0, 0.5],
                 k_hinge=2.0, c_hinge=0.1, phi0=0.2),
        Pendulum("epend", "s_fore2", mass=0.2, length=0.2, axis=[1, 0, 0.3], direction=[0, 1, 0],
                 c_hinge=0.05, elastic=True, k_rod=500.0, c_rod=2.0),
        RigidPayload("payload", "s_upper2", mass=0.4, com=[0.03, -0.02, 0.05],
                     I_c=inertia([0.002, 0.003, 0.004], [1, 1, 1], 0.5)),
    ]
