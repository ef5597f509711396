"""Driven solves: one subsystem stepped against the other's prescribed motion.

* :func:`drive_secondary` (§3.4): the equipment driven by a given primary
  motion, with the thesis's ``"frozen"`` closed form or an ``"integrated"``
  Runge–Kutta method whose stages see the interpolated kinematics;
* :func:`drive_primary` (§3.5): the body alone, loaded by the wrenches a given
  equipment motion implies (body accelerations and wrench solved together).

Prescribed motion is a :class:`SampledMotion` (``q, q̇, q̈`` samples, quintic
Hermite in between).  Every run is one call: a generated C loop over the
compiled step (:mod:`equipoise.codegen.fastrun`), ``mapaccum`` in the VM without a
compiler.
"""

from equipoise.driven.closed_form import smd_transition
from equipoise.driven.motion import SampledMotion
from equipoise.driven.primary import drive_primary, prescribed_load_function
from equipoise.driven.secondary import SOLVERS, UnsupportedEquipmentError, drive_equipment, drive_secondary, frozen_coefficients

__all__ = ["SOLVERS", "SampledMotion", "UnsupportedEquipmentError", "drive_equipment", "drive_primary",
           "drive_secondary", "frozen_coefficients", "prescribed_load_function", "smd_transition"]
