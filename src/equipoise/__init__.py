"""equipoise: how bodies move when they carry equipment, and what the equipment does back.

The primary system (a kinematic tree) carries equipment (secondary systems)
attached at sites.  One dynamics kernel, written once on CasADi symbols,
serves the monolithic reference, co-simulation and predictive dynamics.
"""

from equipoise.system.assembly import System, assemble
from equipoise.equipment import Equipment, Pendulum, PointMassSpring, RigidPayload, SpringMassDamper
from equipoise.model import Body, Inertial, InvalidModelError, Joint, JointSpring, Model, Site, planar_chain
from equipoise.dynamics.records import AttachmentKinematics, Wrench
from equipoise.results import Trajectory
from equipoise.simulation.run import simulate

__version__ = "0.1.0"

__all__ = [
    "AttachmentKinematics", "Body", "Equipment", "Inertial", "InvalidModelError", "Joint", "JointSpring",
    "Model", "Pendulum", "PointMassSpring", "RigidPayload", "Site", "SpringMassDamper", "System",
    "Trajectory", "Wrench", "assemble", "planar_chain", "simulate",
]
