"""FMI co-simulation: equipment as FMUs, both ways.

* :mod:`.export`: :func:`export_fmu`, an item of equipment as an FMI 3 (or FMI 2) co-simulation FMU (CasADi C of its
  dynamics and wrench, its own fixed-step integrator, state get/set, directional derivatives);
* :mod:`.equipment`: :class:`FmuEquipment`, an FMI 3 or FMI 2 co-simulation FMU as an item of equipment, run by
  :func:`~equipoise.coupling.cosimulate` under every scheme the FMU's capabilities allow;
* :mod:`.spec`: the mapping of an FMU's variables onto the boundary records, checked against its
  modelDescription; :mod:`.names`: the records' variable names; :mod:`.unit`: a running FMU (FMPy).

FMPy (the ``fmi`` extra) is imported only when an FMU is read, built or run.
"""

from equipoise.fmi.equipment import FmuEquipment
from equipoise.fmi.export import export_fmu
from equipoise.fmi.names import KIN_NAMES, WRENCH_NAMES

__all__ = ["FmuEquipment", "KIN_NAMES", "WRENCH_NAMES", "export_fmu"]
