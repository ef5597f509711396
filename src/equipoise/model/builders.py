"""Builders for common primary systems."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from equipoise.model.description import GRAVITY_Y_DOWN, Body, Inertial, Joint, JointSpring, Model, Site


def rod_inertia(mass: float, length: float, *, radius_ratio: float = 0.0) -> np.ndarray:
    """Inertia about the centre of mass of a uniform rod along its x axis.

    ``I_yy = I_zz = m L²/12`` (the thesis's (3.4)).  A thin rod has ``I_xx = 0``;
    a positive ``radius_ratio`` (radius / length) gives a solid cylinder,
    ``I_xx = m r²/2`` and ``I_yy = I_zz = m (3 r² + L²)/12``.
    """
    r = radius_ratio * length
    Ixx = 0.5 * mass * r**2
    Iyy = mass * (3 * r**2 + length**2) / 12.0
    return np.diag([Ixx, Iyy, Iyy])


def planar_chain(
    lengths: Sequence[float],
    masses: Sequence[float],
    *,
    name: str = "chain",
    joint_names: Sequence[str] | None = None,
    body_names: Sequence[str] | None = None,
    point_mass: bool = False,
    lower: float = -np.inf,
    upper: float = np.inf,
    damping: Sequence[float] | None = None,
    gravity: Sequence[float] = GRAVITY_Y_DOWN,
) -> Model:
    """A serial chain of uniform rods with revolute joints about z.

    Link ``i`` lies along its body x axis from its joint to its tip, with the
    centre of mass at ``L/2`` and ``I_c = m L²/12`` about z (thin rod).  Joint
    angles are relative: joint 1 from world +X, joint ``i`` from link ``i-1``.
    Sites ``tip<i>`` sit at each link's tip, aligned with the link.
    ``point_mass=True`` drops ``I_c`` (the thesis's one-link reading of (2.5)).
    """
    bodies, joints, sites = planar_chain_parts(
        lengths, masses, joint_names=joint_names, body_names=body_names, point_mass=point_mass,
        lower=lower, upper=upper, damping=damping)
    return Model(name, bodies, joints, sites, gravity=np.asarray(gravity, float))


def planar_chain_parts(
    lengths: Sequence[float],
    masses: Sequence[float],
    *,
    joint_names: Sequence[str] | None = None,
    body_names: Sequence[str] | None = None,
    point_mass: bool = False,
    lower: float = -np.inf,
    upper: float = np.inf,
    damping: Sequence[float] | None = None,
) -> tuple[tuple[Body, ...], tuple[Joint, ...], tuple[Site, ...]]:
    """The bodies, joints and sites of :func:`planar_chain`, not yet checked as a :class:`Model`.

    For callers that validate a description before building it (scenario files).
    """
    n = len(lengths)
    if len(masses) != n:
        raise ValueError(f"planar_chain: {n} lengths but {len(masses)} masses")
    jn = list(joint_names) if joint_names else [f"theta{i + 1}" for i in range(n)]
    bn = list(body_names) if body_names else [f"link{i + 1}" for i in range(n)]
    bodies, joints, sites = [], [], []
    for i, (L, m) in enumerate(zip(lengths, masses)):
        I_c = np.zeros((3, 3)) if point_mass else rod_inertia(m, L)
        bodies.append(Body(bn[i], Inertial(m, [L / 2, 0, 0], I_c)))
        spring = JointSpring(c=float(damping[i])) if damping is not None and damping[i] else None
        joints.append(
            Joint(
                jn[i],
                "revolute",
                None if i == 0 else bn[i - 1],
                bn[i],
                axis=[0, 0, 1],
                p_PJ=[0, 0, 0] if i == 0 else [lengths[i - 1], 0, 0],
                lower=lower,
                upper=upper,
                spring=spring,
            )
        )
        sites.append(Site(f"tip{i + 1}", bn[i], [L, 0, 0]))
    return tuple(bodies), tuple(joints), tuple(sites)
