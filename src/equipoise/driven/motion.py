"""Prescribed motion: coordinates sampled with their rates and accelerations.

A driven solve takes the other subsystem's motion as samples on a time grid
``t_0 < t_1 < ... < t_N``: a coordinate ``q``, its rate ``v = q̇`` and its
acceleration ``a = q̈`` at every sample, as a monolithic :class:`Trajectory`
holds them (columns ``c``, ``c_dot``, ``c_ddot``).

Between samples the motion is the quintic Hermite interpolant of
``(q, v, a)`` at both ends of the step.  It reproduces a smooth motion to
``O(h⁶)`` in ``q``, ``O(h⁵)`` in ``v`` and ``O(h⁴)`` in ``a``, which is what a
fourth-order Runge–Kutta stage needs: a stage derivative wrong by ``O(h⁴)``
adds ``O(h⁵)`` per step, ``O(h⁴)`` over the run.  (Holding the motion over
the step, as the thesis does, costs an ``O(h)`` stage error and first order.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from equipoise.results.trajectory import Trajectory

# Quintic Hermite basis on s ∈ [0, 1]: rows are the coefficient vectors (powers s^0..s^5) of the
# weights of q0, h v0, h² a0, h² a1, h v1, q1.
_BASIS = np.array([
    [1, 0, 0, -10, 15, -6],
    [0, 1, 0, -6, 8, -3],
    [0, 0, 0.5, -1.5, 1.5, -0.5],
    [0, 0, 0, 0.5, -1, 0.5],
    [0, 0, 0, -4, 7, -3],
    [0, 0, 0, 10, -15, 6],
], float)


def _basis_values(s: float, derivative: int) -> np.ndarray:
    """The six basis weights (or their ``derivative``-th s-derivatives) at ``s``."""
    powers = np.arange(6)
    coef = _BASIS.copy()
    for _ in range(derivative):
        coef = coef[:, 1:] * np.arange(1, coef.shape[1])
    return coef @ (s ** powers[: coef.shape[1]])


@dataclass(frozen=True, eq=False)
class SampledMotion:
    """Coordinates ``names`` sampled on ``time`` (N+1): ``q, v, a`` each ``n × (N+1)``."""

    time: np.ndarray
    names: tuple[str, ...]
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.time, float).reshape(-1)
        if t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError("SampledMotion.time: needs at least two finite, strictly increasing samples")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "names", tuple(self.names))
        for field in ("q", "v", "a"):
            x = np.asarray(getattr(self, field), float).reshape(len(self.names), t.size)
            if not np.all(np.isfinite(x)):
                raise ValueError(f"SampledMotion.{field}: non-finite samples")
            x.setflags(write=False)
            object.__setattr__(self, field, x)

    @classmethod
    def from_trajectory(cls, traj: Trajectory, names: Sequence[str]) -> "SampledMotion":
        """The columns ``c, c_dot, c_ddot`` of each coordinate ``c`` in ``names``."""
        names = tuple(names)
        shape = (len(names), len(traj))  # explicit: no coordinates is a 0 × (N+1) motion
        q = np.array([traj[c] for c in names]).reshape(shape)
        v = np.array([traj[c + "_dot"] for c in names]).reshape(shape)
        a = np.array([traj[c + "_ddot"] for c in names]).reshape(shape)
        return cls(traj.time, names, q, v, a)

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def steps(self) -> np.ndarray:
        """Step lengths ``h_i = t_{i+1} − t_i`` (N)."""
        return np.diff(self.time)

    def at_fraction(self, c: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, v, a)`` at ``t_i + c h_i`` for every step (each ``n × N``), quintic Hermite.

        ``c = 0`` and ``c = 1`` return the samples themselves.
        """
        if c == 0.0:
            return self.q[:, :-1], self.v[:, :-1], self.a[:, :-1]
        if c == 1.0:
            return self.q[:, 1:], self.v[:, 1:], self.a[:, 1:]
        if not 0.0 < c < 1.0:
            raise ValueError(f"fraction of the step must lie in [0, 1], got {c}")
        h = self.steps
        ends = (self.q[:, :-1], h * self.v[:, :-1], h * h * self.a[:, :-1],
                h * h * self.a[:, 1:], h * self.v[:, 1:], self.q[:, 1:])
        out = []
        for d in range(3):
            w = _basis_values(c, d)
            out.append(sum(wk * x for wk, x in zip(w, ends)) / h ** d)
        return out[0], out[1], out[2]
