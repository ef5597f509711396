"""Immutable model descriptions, builders and file loading."""

from equipoise.model.builders import planar_chain, planar_chain_parts, rod_inertia
from equipoise.model.description import Body, Inertial, InvalidModelError, Joint, JointSpring, Model, Site

__all__ = ["Body", "Inertial", "InvalidModelError", "Joint", "JointSpring", "Model", "Site",
           "planar_chain", "planar_chain_parts", "rod_inertia"]
