"""equipoise: how bodies move when they carry equipment, and what the equipment does back.

The primary system (a kinematic tree) carries equipment (secondary systems)
attached at sites.  One dynamics kernel, written once on CasADi symbols,
serves the monolithic reference, co-simulation and predictive dynamics.
"""

from .assembly import System, assemble
from .equipment import Equipment, Pendulum, PointMassSpring, RigidPayload, SpringMassDamper
from .model import Body, Inertial, InvalidModelError, Joint, JointSpring, Model, Site, planar_chain
from .records import AttachmentKinematics, Wrench
from .results import Trajectory
from .simulate import simulate

__version__ = "0.1.0"

__all__ = [
    "AttachmentKinematics", "Body", "Equipment", "Inertial", "InvalidModelError", "Joint", "JointSpring",
    "Model", "Pendulum", "PointMassSpring", "RigidPayload", "Site", "SpringMassDamper", "System",
    "Trajectory", "Wrench", "assemble", "planar_chain", "simulate",
]
