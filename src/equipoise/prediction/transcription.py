"""What every transcription provides: the discretization contract, and shared helpers.

A transcription turns the continuous problem into the structured NLP of
:mod:`equipoise.prediction.nlp`.  It owns the decision vector ``w`` and says how
the sample values ``y_j = Φ_j w`` are formed; it knows nothing about the
dynamics, the objectives or the coupling, which enter only through the
pointwise Function.

Sample vector ``y_j`` (the same for every transcription)::

    y = [q (nc); v (nc); a (nc); tau (nt)]

``nc`` coordinates are represented (all of the assembled system's for
simultaneous coupling, the body's alone for staggered), of which the first
``n_primary`` belong to the body.  ``nt`` is the number of torques when the
torques are decision variables (direct collocation) and 0 when they follow
from inverse dynamics (B-splines).

Contract for a :class:`Grid` (what :meth:`Transcription.grid` returns)
-------------------------------------------------------------------------
1. ``nw``, ``Phi`` (``ny·S × nw``, sample-major), ``weights`` (``S``
   quadrature weights, ``∫ ℓ dt ≈ Σ c_j ℓ_j``), ``times`` (``S``),
   ``defects`` (sparse linear rows that must vanish).
2. :meth:`Grid.value_row`: the sparse row giving ``q_i(t)`` (order 0) or
   ``q̇_i(t)`` (order 1) at any ``t`` in the horizon, for boundary conditions
   and waypoints.
3. :meth:`Grid.bounds`: simple bounds from coordinate and torque limits.
4. :meth:`Grid.pack`: a decision vector from sampled guesses of ``q, v, a,
   tau``; :meth:`Grid.unpack`: an :class:`Interpolant` of a solution.
5. ``layout``: a human-readable description of ``w``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sps

# guess(times) -> (q, v, a, tau): arrays nc × len(times) (tau: nt × len(times))
GuessFunction = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Sizes:
    """How many coordinates are represented, and how many torques are decision variables."""

    n_primary: int
    n_equipment: int
    n_torques: int

    @property
    def nc(self) -> int:
        return self.n_primary + self.n_equipment


class Triplets:
    """Accumulates ``(row, col, value)`` entries of a sparse matrix."""

    def __init__(self):
        self.r: list[int] = []
        self.c: list[int] = []
        self.v: list[float] = []

    def add(self, row: int, col: int, val: float) -> None:
        if val != 0.0:
            self.r.append(row), self.c.append(col), self.v.append(float(val))

    def matrix(self, shape) -> sps.csr_matrix:
        return sps.csr_matrix((self.v, (self.r, self.c)), shape=shape)


def simpson_weights(N: int, h: float) -> np.ndarray:
    """Composite Simpson weights on nodes and midpoints in time order (``2N + 1`` samples)."""
    c = np.zeros(2 * N + 1)
    c[0:-1:2] += h / 6
    c[2::2] += h / 6
    c[1::2] = 4 * h / 6
    return c


def hermite(t_nodes: np.ndarray, Y: np.ndarray, dY: np.ndarray, times: np.ndarray):
    """Cubic Hermite interpolation of rows ``Y`` with slopes ``dY`` (both ``n × len(t_nodes)``).

    Returns the values and their time derivatives at ``times``.
    """
    k = np.clip(np.searchsorted(t_nodes, times, side="right") - 1, 0, t_nodes.size - 2)
    h = t_nodes[k + 1] - t_nodes[k]
    s = (times - t_nodes[k]) / h
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10, d01, d11 = (6 * s**2 - 6 * s) / h, 3 * s**2 - 4 * s + 1, (-6 * s**2 + 6 * s) / h, 3 * s**2 - 2 * s
    y0, y1, m0, m1 = Y[:, k], Y[:, k + 1], dY[:, k], dY[:, k + 1]
    val = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1
    der = d00 * y0 + d10 * m0 + d01 * y1 + d11 * m1
    return val, der


def hermite_coefficients(s: float, h: float, order: int) -> tuple[float, float, float, float]:
    """Weights of ``(y_k, y'_k, y_k+1, y'_k+1)`` in the cubic Hermite value (order 0) or slope (1) at ``s``."""
    if order == 0:
        return 2 * s**3 - 3 * s**2 + 1, h * (s**3 - 2 * s**2 + s), -2 * s**3 + 3 * s**2, h * (s**3 - s**2)
    return (6 * s**2 - 6 * s) / h, 3 * s**2 - 4 * s + 1, (-6 * s**2 + 6 * s) / h, 3 * s**2 - 2 * s


@dataclass(frozen=True, eq=False)
class Interpolant:
    """A solution as functions of time: ``at(times) -> (q, v, a, tau)``.

    ``tau`` is ``None`` where the torques follow from inverse dynamics (the
    caller evaluates them); every array is ``rows × len(times)``.
    """

    fn: Callable[[np.ndarray], tuple]
    horizon: float

    def at(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        t = np.asarray(times, float).reshape(-1)
        tol = 1e-9 * max(1.0, self.horizon)
        if t.size and (t.min() < -tol or t.max() > self.horizon + tol):
            raise ValueError(f"times must lie in [0, {self.horizon}] s")
        return self.fn(np.clip(t, 0.0, self.horizon))


class Grid(ABC):
    """A transcription on a horizon (see the module docstring for the contract)."""

    sizes: Sizes
    horizon: float
    nw: int
    Phi: sps.csr_matrix
    weights: np.ndarray
    times: np.ndarray
    defects: sps.csr_matrix
    layout: str

    @property
    def ny(self) -> int:
        return 3 * self.sizes.nc + self.sizes.n_torques

    @abstractmethod
    def value_row(self, i: int, order: int, t: float) -> sps.csr_matrix:
        """``1 × nw`` row: coordinate ``i``'s value (order 0) or rate (order 1) at time ``t``."""

    @abstractmethod
    def bounds(self, q_lo, q_hi, tau_lo, tau_hi) -> tuple[np.ndarray, np.ndarray]:
        """``(lbx, ubx)`` from per-coordinate and per-torque limits (``±inf`` for none)."""

    @abstractmethod
    def pack(self, guess: GuessFunction) -> np.ndarray:
        """A decision vector from a guess of the sampled trajectories."""

    @abstractmethod
    def unpack(self, w: np.ndarray) -> Interpolant:
        """The solution ``w`` as an :class:`Interpolant`."""

    def output_times(self) -> np.ndarray:
        """The default fine output grid: the sample times."""
        return self.times.copy()

    def _check_time(self, t: float) -> float:
        tol = 1e-9 * max(1.0, self.horizon)
        if not (-tol <= t <= self.horizon + tol):
            raise ValueError(f"time {t} s lies outside the horizon [0, {self.horizon}] s")
        return min(max(float(t), 0.0), self.horizon)


class Transcription(ABC):
    """User-facing choice of a transcription; :meth:`grid` builds it on a horizon."""

    name: str = "transcription"
    torques_are_variables: bool = True

    intervals: int  # sample intervals; the default output grid has 2·intervals + 1 points

    @abstractmethod
    def grid(self, horizon: float, sizes: Sizes) -> Grid:
        """The transcription on ``[0, horizon]`` for these sizes."""
