"""Steppers with init/step over continuous dynamics; Runge–Kutta tableaux as data."""

from equipoise.integrate.steppers import FixedStepper, NonFiniteStateError, rk_step_function
from equipoise.integrate.tableau import EULER, HEUN, RK3, RK4, TABLEAUX, ButcherTableau, resolve_tableau

__all__ = ["ButcherTableau", "EULER", "FixedStepper", "HEUN", "NonFiniteStateError", "RK3", "RK4", "TABLEAUX",
           "resolve_tableau", "rk_step_function"]
