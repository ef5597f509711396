"""Secondary systems: one narrow interface and the equipment library."""

from .base import Equipment
from .types import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper

__all__ = ["Equipment", "Pendulum", "PointMassSpring", "RigidPayload", "SpringMassDamper"]
