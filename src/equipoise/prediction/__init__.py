"""Predictive dynamics with equipment (thesis Ch. 4–5): find the motion by optimization.

Problem (:class:`PredictionProblem`), objectives (:class:`Effort`,
:class:`Tracking`), transcriptions (:class:`HermiteSimpson`,
:class:`Trapezoidal`, :class:`BSpline`), couplings (:class:`Simultaneous`,
:class:`Staggered`), and :func:`predict`, which returns a
:class:`PredictionResult`.  See ``docs/prediction.md``.
"""

from equipoise.prediction.bspline import BSpline
from equipoise.prediction.collocation import HermiteSimpson, Trapezoidal
from equipoise.prediction.coupling import Simultaneous, Staggered
from equipoise.prediction.mocap import MotionData, MotionFileError, read_motion
from equipoise.prediction.objectives import Effort, Objective, Tracking
from equipoise.prediction.problem import EquipmentState, InvalidProblemError, PredictionProblem, StateTarget, static_equilibrium
from equipoise.prediction.result import (CouplingDivergedError, CouplingError, CouplingStalledError, PredictionError, PredictionResult,
                     SolverFailedError, StartReport)
from equipoise.prediction.solve import SolverOptions, predict

TRANSCRIPTIONS = {"hermite-simpson": HermiteSimpson, "trapezoidal": Trapezoidal, "bspline": BSpline}

__all__ = [
    "BSpline", "CouplingDivergedError", "CouplingError", "CouplingStalledError", "Effort", "EquipmentState",
    "HermiteSimpson", "InvalidProblemError", "MotionData", "MotionFileError", "Objective", "PredictionError",
    "PredictionProblem", "PredictionResult", "Simultaneous", "SolverFailedError", "SolverOptions", "Staggered",
    "StartReport", "StateTarget", "TRANSCRIPTIONS", "Tracking", "Trapezoidal", "predict", "read_motion",
    "static_equilibrium",
]
