"""Co-simulation of a body and its equipment: subsystems stepped apart, exchanging only records.

* :mod:`.interface`: the subsystems as steppers over polynomial inputs (:class:`Partition`);
* :mod:`.schemes`: ``zoh`` (the thesis), ``extrapolate``, ``iterate``, ``implicit``;
* :mod:`.master`: :func:`cosimulate` (a whole run in two calls, no Python per step) and :class:`CosimMaster`;
* :mod:`.errors`: typed failures with their likely cause;
* :mod:`.study`: convergence (errors against the monolithic reference, fitted orders) and stability.
"""

from .errors import CouplingDivergedError, CouplingError, CouplingNotConvergedError
from .interface import Partition, SubsystemMethod
from .master import CosimMaster, CosimResult, cosimulate, initial_exchange
from .schemes import SCHEMES, ZOH, CouplingScheme, Extrapolate, Implicit, Iterate, make_scheme

__all__ = ["CosimMaster", "CosimResult", "CouplingDivergedError", "CouplingError", "CouplingNotConvergedError",
           "CouplingScheme", "Extrapolate", "Implicit", "Iterate", "Partition", "SCHEMES", "SubsystemMethod", "ZOH",
           "cosimulate", "initial_exchange", "make_scheme"]
