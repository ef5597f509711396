"""Explicit Runge–Kutta methods as data (Butcher tableaux)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from equipoise.errors import InputError


@dataclass(frozen=True, eq=False)
class ButcherTableau:
    """An explicit Runge–Kutta method: ``A`` strictly lower triangular, weights ``b``, nodes ``c``."""

    name: str
    order: int
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray

    def __post_init__(self):
        A, b, c = (np.asarray(x, float) for x in (self.A, self.b, self.c))
        s = len(b)
        if A.shape != (s, s) or c.shape != (s,):
            raise ValueError(f"{self.name}: inconsistent tableau shapes")
        if np.any(np.triu(A) != 0):
            raise ValueError(f"{self.name}: A must be strictly lower triangular (explicit method)")
        if not np.isclose(b.sum(), 1.0) or not np.allclose(A.sum(axis=1), c):
            raise ValueError(f"{self.name}: tableau violates sum(b)=1 or row-sum(A)=c")
        for name, x in (("A", A), ("b", b), ("c", c)):
            x.setflags(write=False)
            object.__setattr__(self, name, x)

    @property
    def stages(self) -> int:
        return len(self.b)


EULER = ButcherTableau("euler", 1, [[0.0]], [1.0], [0.0])
HEUN = ButcherTableau("heun", 2, [[0, 0], [1, 0]], [0.5, 0.5], [0, 1])
RK3 = ButcherTableau("rk3", 3, [[0, 0, 0], [0.5, 0, 0], [-1, 2, 0]], [1 / 6, 2 / 3, 1 / 6], [0, 0.5, 1])
RK4 = ButcherTableau(
    "rk4", 4,
    [[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
    [1 / 6, 1 / 3, 1 / 3, 1 / 6], [0, 0.5, 0.5, 1],
)

TABLEAUX = {t.name: t for t in (EULER, HEUN, RK3, RK4)}


def resolve_tableau(method) -> ButcherTableau:
    """A fixed-step method given by name (``"rk4"``, ``"rk3"``, ``"heun"``, ``"euler"``) or as a tableau.

    Every mode names its integrator this way (``method=``), so a user-defined
    :class:`ButcherTableau` goes wherever a built-in name does.
    """
    if isinstance(method, ButcherTableau):
        return method
    if isinstance(method, str) and method in TABLEAUX:
        return TABLEAUX[method]
    raise InputError(f"unknown fixed-step method {method!r}; choose one of {', '.join(TABLEAUX)} or pass a "
                     "ButcherTableau")
