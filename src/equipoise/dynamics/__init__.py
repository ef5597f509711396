"""The primary kernel on CasADi symbols (Featherstone's recursive algorithms)."""

from equipoise.dynamics.functions import model_functions
from equipoise.dynamics.kernel import (Base, aba, crba, forward_dynamics, forward_dynamics_base_force,
                                       forward_dynamics_kinematics, forward_kinematics, inverse_dynamics,
                                       kinetic_energy, passive_forces, potential_energy, rnea, site_jacobian,
                                       site_kinematics, sites_kinematics)

__all__ = ["Base", "aba", "crba", "forward_dynamics", "forward_dynamics_base_force", "forward_dynamics_kinematics",
           "forward_kinematics", "inverse_dynamics", "kinetic_energy", "model_functions", "passive_forces",
           "potential_energy", "rnea", "site_jacobian", "site_kinematics", "sites_kinematics"]
