"""Secondary systems: one narrow interface and the equipment library."""

from equipoise.equipment.base import Equipment
from equipoise.equipment.types import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper

__all__ = ["Equipment", "Pendulum", "PointMassSpring", "RigidPayload", "SpringMassDamper"]
