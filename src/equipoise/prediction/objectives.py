"""Objective terms: each is a weighted integral ``w ∫ ℓ(q, v, a, tau, p(t)) dt``.

A term gives its integrand on ``SX`` symbols at one sample and the values of
its time-varying parameters ``p(t)`` at the sample times; the transcription
supplies the quadrature.  Parameters travel as NLP parameters, so tracking
other data does not rebuild the NLP.

* :class:`Effort`: ``Σ_i (tau_i / s_i)²``, with ``s_i = 1`` or, normalised,
  the torque limit of coordinate ``i`` (N·m or N);
* :class:`Acceleration`: ``Σ_i a_i²`` over the body's coordinates, a small
  regulariser that keeps lightly loaded joints (a wrist, a neck) from chattering
  between samples, which effort alone hardly notices;
* :class:`Tracking` (follow-mocap): ``Σ_i (θ_d,i(t) − θ_i)²`` over named
  coordinates, ``θ_d`` from a :class:`~equipoise.prediction.mocap.MotionData`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from equipoise.prediction.mocap import MotionData


@dataclass(frozen=True, eq=False)
class PointSymbols:
    """What an integrand sees at one sample.

    ``q, v, a``: the body's coordinates (``names``) and ``tau`` its torques;
    ``tau_scale``: torque limits (``inf`` where none); ``rotational``: per
    coordinate, whether it is an angle.
    """

    q: ca.SX
    v: ca.SX
    a: ca.SX
    tau: ca.SX
    names: tuple[str, ...]
    tau_scale: np.ndarray
    rotational: tuple[bool, ...]


class Objective(ABC):
    """One weighted term of the objective."""

    weight: float
    label: str

    def n_param(self, names: tuple[str, ...]) -> int:
        return 0

    @abstractmethod
    def integrand(self, s: PointSymbols, p: ca.SX) -> ca.SX:
        """The (unweighted) integrand at one sample; ``p`` holds :meth:`n_param` values."""

    def parameters(self, names: tuple[str, ...], rotational: tuple[bool, ...], times: np.ndarray) -> np.ndarray:
        """``n_param × len(times)`` parameter values."""
        return np.zeros((0, len(times)))

    def problems(self, names: tuple[str, ...], torque_limits: dict[str, float], horizon: float) -> list[str]:
        """Every reason this term cannot be used on these coordinates (empty if fine)."""
        out = []
        if not (np.isfinite(self.weight) and self.weight >= 0):
            out.append(f"objectives.{self.label}.weight: must be a finite number >= 0, got {self.weight}")
        return out


@dataclass(frozen=True)
class Effort(Objective):
    """Dynamic effort ``Σ∫ tau_i² dt``; ``normalized`` divides each torque by its limit."""

    weight: float = 1.0
    normalized: bool = False
    label: str = field(default="effort")

    def integrand(self, s: PointSymbols, p: ca.SX) -> ca.SX:
        if self.normalized:
            return ca.sumsqr(s.tau / ca.DM(s.tau_scale))
        return ca.sumsqr(s.tau)

    def problems(self, names, torque_limits, horizon) -> list[str]:
        out = super().problems(names, torque_limits, horizon)
        if self.normalized:
            missing = [n for n in torque_limits if not np.isfinite(torque_limits[n])]
            if missing:
                out.append(f"objectives.{self.label}.normalized: needs a torque limit for every joint; "
                           f"none for {', '.join(missing)}")
        return out


@dataclass(frozen=True)
class Acceleration(Objective):
    """``Σ∫ a_i² dt`` over the body's coordinates (rad²/s³ or m²/s³), or only the named ``coordinates``
    (a floating base's, say): a regulariser."""

    weight: float = 1e-3
    label: str = field(default="acceleration")
    coordinates: tuple = ()  # empty: every body coordinate

    def __post_init__(self):
        object.__setattr__(self, "coordinates", tuple(self.coordinates))

    def integrand(self, s: PointSymbols, p: ca.SX) -> ca.SX:
        if not self.coordinates:
            return ca.sumsqr(s.a)
        return ca.sumsqr(ca.vertcat(*[s.a[s.names.index(c)] for c in self.coordinates]))

    def problems(self, names, torque_limits, horizon) -> list[str]:
        out = super().problems(names, torque_limits, horizon)
        return out + [f"objectives.{self.label}.coordinates: no body coordinate '{c}'"
                      for c in self.coordinates if c not in names]


@dataclass(frozen=True, eq=False)
class Tracking(Objective):
    """Follow-mocap ``Σ∫ (θ_d,i − θ_i)² dt`` over ``coordinates`` (default: every column the data has)."""

    data: MotionData
    coordinates: tuple[str, ...] | None = None
    weight: float = 1.0
    label: str = "track"

    def tracked(self, names: tuple[str, ...]) -> tuple[str, ...]:
        if self.coordinates is not None:
            return tuple(self.coordinates)
        return tuple(n for n in names if self.data.column_for(n) is not None)

    def n_param(self, names) -> int:
        return len(self.tracked(names))

    def integrand(self, s: PointSymbols, p: ca.SX) -> ca.SX:
        idx = [s.names.index(n) for n in self.tracked(s.names)]
        return ca.sumsqr(p - ca.vertcat(*[s.q[i] for i in idx])) if idx else ca.SX(0)

    def parameters(self, names, rotational, times) -> np.ndarray:
        tr = self.tracked(names)
        return np.array([self.data.values(n, times, rotational=rotational[names.index(n)]) for n in tr]
                        ).reshape(len(tr), len(times))

    def problems(self, names, torque_limits, horizon) -> list[str]:
        out = super().problems(names, torque_limits, horizon)
        tr = self.tracked(names)
        if not tr:
            out.append(f"objectives.{self.label}: the data ({self.data.source}) has no column for any of "
                       f"the coordinates {', '.join(names)}")
        for n in tr:
            if n not in names:
                out.append(f"objectives.{self.label}.coordinates: no coordinate '{n}' (have {', '.join(names)})")
            elif self.data.column_for(n) is None:
                out.append(f"objectives.{self.label}.coordinates: the data ({self.data.source}) has no column for '{n}'")
        t = self.data.time
        if t[0] > 1e-12 or t[-1] < horizon - 1e-9:
            out.append(f"objectives.{self.label}: the data covers [{t[0]}, {t[-1]}] s, not the horizon [0, {horizon}] s")
        return out
