"""Co-simulation of a body and its equipment: subsystems stepped apart, exchanging only records.

* :mod:`.interface`: the subsystems as steppers over polynomial inputs (:class:`Partition`);
* :mod:`.schemes`: ``zoh`` (the thesis), ``extrapolate``, ``iterate``, ``implicit``; ``make_scheme`` by name,
  ``parse_scheme`` by label (``implicit2-c1``);
* :mod:`.master`: :func:`cosimulate` (a whole run in two calls, no Python per step) and :class:`CosimMaster`;
* :mod:`.ecco`: :class:`ECCO`, the macro step sized by the couplings' energy residual (``step_control=``);
* :mod:`.errors`: typed failures with their likely cause;
"""

from equipoise.coupling.ecco import ECCO
from equipoise.coupling.errors import CouplingDivergedError, CouplingError, CouplingNotConvergedError
from equipoise.coupling.interface import Partition, SubsystemMethod
from equipoise.coupling.master import CosimMaster, CosimResult, cosimulate, initial_exchange
from equipoise.coupling.labels import parse_scheme, resolve_scheme
from equipoise.coupling.schemes import SCHEMES, ZOH, CouplingScheme, Extrapolate, Implicit, Iterate, make_scheme

__all__ = ["ECCO", "CosimMaster", "CosimResult", "CouplingDivergedError", "CouplingError", "CouplingNotConvergedError",
           "CouplingScheme", "Extrapolate", "Implicit", "Iterate", "Partition", "SCHEMES", "SubsystemMethod", "ZOH",
           "cosimulate", "initial_exchange", "make_scheme", "parse_scheme", "resolve_scheme"]
