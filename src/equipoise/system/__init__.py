"""A body with its equipment: the monolithic assembly, its Functions, and the two subsystems.

* :mod:`.assembly`: :func:`assemble` grafts each item's subtree onto the body (:class:`System`);
* :mod:`.monolithic`: :class:`SystemFunctions`, the assembled system's ODE, outputs and energy;
* :mod:`.subsystems`: :class:`PrimarySubsystem` and :class:`EquipmentSubsystem`, body and equipment as
  separate subsystems that exchange only the two records of :mod:`equipoise.dynamics.records`.
"""

from equipoise.system.assembly import System, assemble
from equipoise.system.monolithic import SystemFunctions
from equipoise.system.subsystems import EquipmentSubsystem, PrimarySubsystem, site_wrenches

__all__ = ["EquipmentSubsystem", "PrimarySubsystem", "System", "SystemFunctions", "assemble", "site_wrenches"]
