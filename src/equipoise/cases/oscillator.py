"""The two-mass oscillator, the standard benchmark of co-simulation methods, from equipoise's own pieces.

Mass ``m1`` slides along world x on a spring ``k1`` and damper ``c1`` to the
ground (a one-DOF prismatic body with a joint spring); mass ``m2`` is a
:class:`~equipoise.equipment.types.SpringMassDamper` at the slider's site,
coupled to it by the spring-damper ``k2``, ``c2`` along x: the body and the
item are the two subsystems, and the coupling is the stiff spring between
them.  No gravity (the motion is horizontal).
"""

from __future__ import annotations

import numpy as np

from equipoise.equipment.types import SpringMassDamper
from equipoise.model.description import Body, Inertial, Joint, JointSpring, Model, Site
from equipoise.system.assembly import System, assemble

TWO_MASS = {"m1": 1.0, "k1": 100.0, "c1": 0.1, "m2": 1.0, "k2": 1.0e4, "c2": 1.0}
TWO_MASS_X0 = {"x1": 0.0, "r": 0.1}  # m: the slider at rest at its spring's rest, m2 pulled 0.1 m out


def two_mass_oscillator(*, m1: float = TWO_MASS["m1"], k1: float = TWO_MASS["k1"], c1: float = TWO_MASS["c1"],
                        m2: float = TWO_MASS["m2"], k2: float = TWO_MASS["k2"],
                        c2: float = TWO_MASS["c2"]) -> tuple[System, np.ndarray]:
    """``(system, x0)``: the slider (coordinate ``x1``) carrying the item ``m2`` (coordinate ``m2.r``)."""
    point = np.diag([1e-9, 1e-9, 1e-9])  # a point mass; the slider does not rotate
    body = Body("cart", Inertial(m1, np.zeros(3), point))
    joint = Joint("x1", "prismatic", None, "cart", axis=(1.0, 0.0, 0.0), spring=JointSpring(k=k1, c=c1))
    model = Model("two-mass", (body,), (joint,), (Site("s", "cart"),), gravity=np.zeros(3))
    system = assemble(model, [SpringMassDamper("m2", "s", mass=m2, k=k2, c=c2)])
    q0 = np.zeros(system.nq)
    q0[0], q0[1] = TWO_MASS_X0["x1"], TWO_MASS_X0["r"]
    return system, np.r_[q0, np.zeros(system.nq)]
