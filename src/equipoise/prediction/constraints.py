"""Pointwise path constraints: rows ``lo ≤ c(q, v, a, tau) ≤ hi`` at every sample or at given times.

A :class:`PathConstraint` adds rows to the pointwise Function of the
structured NLP (:mod:`.nlp`), so it costs nothing in assembly and gets exact
derivatives like the dynamics.  It sees one sample through a
:class:`PathContext`: the represented coordinates, rates and accelerations,
the body's torques and the coupling's parameters.  ``times=None`` applies the
rows at every sample; a tuple of times applies them only at the samples at
those times (each must be a sample time of the grid, such as ``0`` and the
horizon; elsewhere the rows are free).

* :class:`SitePosition`: a site's world position (chosen axes) at given times:
  a task-space boundary condition such as "the hands at 0.2 m height at t = 0".
* :class:`SiteAhead`: a site stays ahead (+x) of another at every sample (the box before the belly).
* :class:`StillAt`: every body acceleration zero at a time (a static start or end).
* :class:`CoordinateRange`: coordinates within limits at every sample, midpoints included.
* :class:`SiteHeight`: a site stays above a height at every sample (the head
  above the hips: a trunk that does not fold through the thighs).
* :class:`~equipoise.prediction.contact.GroundContact` (in :mod:`.contact`):
  ground reaction, friction and centre of pressure for a body standing on the ground.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.errors import InputError
from equipoise.system.assembly import System


@dataclass(frozen=True, eq=False)
class PathContext:
    """What a path constraint sees at one sample.

    ``q, v, a``: the represented coordinates (the assembled system's with
    simultaneous coupling, the body's alone with staggered); ``tau``: the
    body's torques; ``p_dyn``: the coupling's parameters (staggered: the
    exchanged wrenches or equipment states); ``coupling``: the coupling object.
    """

    system: System
    coupling: object
    q: ca.SX
    v: ca.SX
    a: ca.SX
    tau: ca.SX
    p_dyn: ca.SX
    forces: ca.SX | None = None  # contact forces (decision variables, .point_contact), when the problem has them

    @property
    def q_body(self):
        return self.q[: self.system.primary.nq]


class PathConstraint(ABC):
    """Rows ``lower ≤ expression ≤ upper`` (see the module docstring)."""

    label: str
    times: tuple[float, ...] | None

    @abstractmethod
    def expression(self, ctx: PathContext) -> ca.SX:
        """The constraint values at one sample (a column)."""

    @abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)``, one entry per row."""

    def problems(self, problem) -> list[str]:
        """Every reason the constraint cannot apply to ``problem`` (empty if fine)."""
        out = []
        for t in self.times or ():
            if not (np.isfinite(t) and 0 <= t <= problem.horizon * (1 + 1e-12)):
                out.append(f"constraints.{self.label}.time: {t} s lies outside the horizon [0, {problem.horizon}] s")
        return out


def sample_mask(constraint: PathConstraint, times: np.ndarray) -> np.ndarray:
    """Which samples the constraint applies at (raises :class:`~equipoise.errors.InputError`, a ``ValueError``,
    naming a time that is not a sample)."""
    times = np.asarray(times, float)
    if constraint.times is None:
        return np.ones(times.size, bool)
    mask = np.zeros(times.size, bool)
    for t in constraint.times:
        hit = np.abs(times - t) <= 1e-9 * max(1.0, abs(t))
        if not hit.any():
            raise InputError(f"constraint {constraint.label}: t = {t} s is not a sample time of the grid; "
                             f"choose a node time (such as 0 or the horizon)")
        mask |= hit
    return mask


AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True, eq=False)
class SitePosition(PathConstraint):
    """The world position of body site ``site`` along the given axes at ``times``: ``p_W[axis] = value`` (m).

    ``position`` maps axis names (``x``, ``y``, ``z``) to values; ``tolerance``
    widens each row to ``value ± tolerance``.
    """

    site: str
    time: float
    position: dict = field(default_factory=dict)
    tolerance: float = 0.0
    label: str = ""

    def __post_init__(self):
        object.__setattr__(self, "time", float(self.time))
        object.__setattr__(self, "position", {str(k): float(v) for k, v in dict(self.position).items()})
        if not self.label:
            object.__setattr__(self, "label", f"site.{self.site}(t={self.time:g})")

    @property
    def times(self):
        return (self.time,)

    def expression(self, ctx: PathContext) -> ca.SX:
        body = ctx.system.primary
        p = K.site_kinematics(body, self.site, ctx.q_body).p_WS
        return ca.vertcat(*[p[AXES[k]] for k in self.position])

    def bounds(self):
        v = np.array(list(self.position.values()), float)
        return v - self.tolerance, v + self.tolerance

    def problems(self, problem) -> list[str]:
        out = super().problems(problem)
        body = problem.system.primary
        if self.site not in {s.name for s in body.sites}:
            out.append(f"constraints.{self.label}: no body site '{self.site}' "
                       f"(have {', '.join(s.name for s in body.sites)})")
        bad = [k for k in self.position if k not in AXES]
        if bad or not self.position:
            out.append(f"constraints.{self.label}: axes must be some of x, y, z, got {', '.join(bad) or 'none'}")
        if not all(np.isfinite(v) for v in self.position.values()):
            out.append(f"constraints.{self.label}: non-finite position")
        if not (np.isfinite(self.tolerance) and self.tolerance >= 0):
            out.append(f"constraints.{self.label}.tolerance: must be >= 0")
        return out


@dataclass(frozen=True, eq=False)
class SiteHeight(PathConstraint):
    """Body site ``site`` stays at least ``lower`` (m) above the floor ``y = 0`` (world ``y``), at every sample
    (``times=None``) or at the samples at ``times`` only."""

    site: str
    lower: float
    label: str = ""
    times: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "lower", float(self.lower))
        if self.times is not None:
            object.__setattr__(self, "times", tuple(float(t) for t in self.times))
        if not self.label:
            object.__setattr__(self, "label", f"site.{self.site} height")

    def expression(self, ctx: PathContext) -> ca.SX:
        return K.site_kinematics(ctx.system.primary, self.site, ctx.q_body).p_WS[1]

    def bounds(self):
        return np.array([self.lower]), np.array([np.inf])

    def problems(self, problem) -> list[str]:
        body = problem.system.primary
        out = super().problems(problem)
        if self.site not in {s.name for s in body.sites}:
            out.append(f"constraints.{self.label}: no body site '{self.site}' "
                       f"(have {', '.join(s.name for s in body.sites)})")
        if not np.isfinite(self.lower):
            out.append(f"constraints.{self.label}.lower: must be finite, got {self.lower}")
        return out


@dataclass(frozen=True, eq=False)
class StillAt(PathConstraint):
    """Every body coordinate's acceleration is zero at ``time``: with ``v = 0`` there (a
    :class:`~equipoise.prediction.problem.StateTarget`), the body is in static equilibrium at that instant.

    The acceleration is a control of the collocation, so this fixes a control at one instant: the
    continuous problem does not see it, and its effect on the optimum falls only as the grid's first
    order (the box lift's objective converged at order 1 with it, at 4 without)."""

    time: float
    label: str = ""

    def __post_init__(self):
        object.__setattr__(self, "time", float(self.time))
        if not self.label:
            object.__setattr__(self, "label", f"still(t={self.time:g})")

    @property
    def times(self):
        return (self.time,)

    def expression(self, ctx: PathContext) -> ca.SX:
        return ctx.a[: ctx.system.primary.nq]

    def bounds(self):
        return np.zeros(self._n), np.zeros(self._n)

    def problems(self, problem) -> list[str]:
        object.__setattr__(self, "_n", problem.system.primary.nq)
        return super().problems(problem)


@dataclass(frozen=True, eq=False)
class CoordinateRange(PathConstraint):
    """Body coordinates within ``limits`` (name -> (lower, upper)) at *every* sample, midpoints included,
    and the rates of ``rate_coordinates`` within ``±max_rate`` (rad/s or m/s).

    The problem's joint limits bound the node values only (simple bounds);
    between nodes the interpolant can swing past them, which a fast,
    lightly loaded joint exploits.  These rows close that gap.
    """

    limits: dict
    max_rate: float = np.inf
    rate_coordinates: tuple = ()
    label: str = "coordinate range"
    times = None

    def expression(self, ctx: PathContext) -> ca.SX:
        names = ctx.system.primary.coordinate_names
        return ca.vertcat(*[ctx.q[names.index(c)] for c in self.limits],
                          *[ctx.v[names.index(c)] for c in self.rate_coordinates])

    def bounds(self):
        n = len(self.rate_coordinates)
        lo = [float(v[0]) for v in self.limits.values()] + [-self.max_rate] * n
        hi = [float(v[1]) for v in self.limits.values()] + [self.max_rate] * n
        return np.array(lo), np.array(hi)

    def problems(self, problem) -> list[str]:
        names = problem.system.primary.coordinate_names
        out = [f"constraints.{self.label}.{c}: no body coordinate '{c}'"
               for c in [*self.limits, *self.rate_coordinates] if c not in names]
        if self.rate_coordinates and not self.max_rate > 0:
            out.append(f"constraints.{self.label}.max_rate: must be > 0, got {self.max_rate}")
        if not self.limits and not self.rate_coordinates:
            out.append(f"constraints.{self.label}: bounds nothing (no limits, no rates)")
        return out


@dataclass(frozen=True, eq=False)
class SiteAhead(PathConstraint):
    """Body site ``site`` stays at least ``distance`` (m) ahead (world ``+x``) of site ``of`` at every sample:
    a box held in the hands stays in front of the belly instead of passing through the trunk."""

    site: str
    of: str
    distance: float = 0.0
    label: str = ""
    times = None

    def __post_init__(self):
        object.__setattr__(self, "distance", float(self.distance))
        if not self.label:
            object.__setattr__(self, "label", f"site.{self.site} ahead of {self.of}")

    def expression(self, ctx: PathContext) -> ca.SX:
        body = ctx.system.primary
        kin = K.sites_kinematics(body, K.forward_kinematics(body, ctx.q_body), (self.site, self.of))
        return kin[0].p_WS[0] - kin[1].p_WS[0]

    def bounds(self):
        return np.array([self.distance]), np.array([np.inf])

    def problems(self, problem) -> list[str]:
        sites = {s.name for s in problem.system.primary.sites}
        out = [f"constraints.{self.label}: no body site '{s}'" for s in (self.site, self.of) if s not in sites]
        if not np.isfinite(self.distance):
            out.append(f"constraints.{self.label}.distance: must be finite, got {self.distance}")
        return out
