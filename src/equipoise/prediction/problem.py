"""The prediction problem: what to find, independent of how it is transcribed.

Find the body's motion ``q(t)`` and torques ``tau(t)`` on ``[0, T]``, with the
equipment moving as its dynamics dictate, that minimise

    J = Σ_k w_k ∫_0^T ℓ_k(q, q̇, q̈, tau, t) dt

subject to

* the equations of motion of body and equipment (their coupling is chosen
  at solve time: simultaneous or staggered);
* joint limits ``q_lo ≤ q_i ≤ q_hi`` (default ``−π ≤ θ ≤ π`` for revolute
  joints without model limits) and optional torque limits ``|tau_i| ≤ s_i``;
* boundary conditions and waypoints: prescribed ``q_i`` and/or ``q̇_i`` at
  given times (:class:`StateTarget`);
* the equipment's initial state (each item's default, its static
  equilibrium in the initial pose, or given values);
* optionally, periodicity (:class:`Periodic`): the state at the horizon
  repeats the state at 0, with coordinates relabelled (a step's left and
  right legs swapped) and shifted (the distance walked).

A :class:`PredictionProblem` is immutable and validated on construction:
:class:`InvalidProblemError` lists every problem at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from equipoise.system.assembly import System
from equipoise.prediction.objectives import Objective
from equipoise.errors import InputError, InvalidProblemError
from equipoise.prediction.equilibrium import static_equilibrium  # noqa: F401  (re-exported)



@dataclass(frozen=True)
class StateTarget:
    """Coordinates ``q`` (rad or m) and/or rates ``v`` (rad/s or m/s) prescribed at ``time`` (s)."""

    time: float
    q: Mapping[str, float] = field(default_factory=dict)
    v: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "time", float(self.time))
        object.__setattr__(self, "q", {str(k): float(x) for k, x in dict(self.q).items()})
        object.__setattr__(self, "v", {str(k): float(x) for k, x in dict(self.v).items()})


@dataclass(frozen=True)
class EquipmentState:
    """An item's initial ``[q_e; v_e]``."""

    q: tuple[float, ...]
    v: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "q", tuple(float(x) for x in self.q))
        object.__setattr__(self, "v", tuple(float(x) for x in self.v))


@dataclass(frozen=True)
class Periodic:
    """The state at the horizon repeats the state at 0: for every represented coordinate ``c`` (body and,
    with simultaneous coupling, equipment) ``q_c(T) = q_s(0) + shift[c]`` and ``v_c(T) = v_s(0)``, with
    ``s = swap.get(c, c)``.  ``swap`` must be a permutation (a symmetric step lists ``hip_r: hip_l`` and
    ``hip_l: hip_r``); ``shift`` in m or rad (the step length on the forward translation)."""

    swap: Mapping[str, str] = field(default_factory=dict)
    shift: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "swap", {str(k): str(v) for k, v in dict(self.swap).items()})
        object.__setattr__(self, "shift", {str(k): float(v) for k, v in dict(self.shift).items()})

    def problems(self, names) -> list[str]:
        out = [f"periodic.{kind}.{k}: no coordinate '{k}'" for kind, d in (("swap", self.swap), ("shift", self.shift))
               for k in d if k not in names]
        out += [f"periodic.swap.{k}: no coordinate '{v}'" for k, v in self.swap.items() if v not in names]
        if sorted(self.swap) != sorted(self.swap.values()):
            out.append("periodic.swap: must be a permutation (every coordinate it moves must also be moved to)")
        out += [f"periodic.shift.{k}: non-finite value {v}" for k, v in self.shift.items() if not np.isfinite(v)]
        return out


EQUIPMENT_START = ("default", "equilibrium", "rest", "free")


@dataclass(frozen=True, eq=False)
class PredictionProblem:
    """A predictive-dynamics problem on an assembled :class:`~equipoise.system.assembly.System`.

    ``equipment_initial``: ``"default"`` (each item's ``initial_state()``),
    ``"equilibrium"`` (stable static equilibrium in the initial pose, :mod:`.equilibrium`, which must
    then prescribe every body coordinate) or a mapping item name →
    :class:`EquipmentState`, or ``"rest"`` (simultaneous coupling: the equipment starts at rest, ``v_e = a_e = 0``,
    in static equilibrium in whatever initial pose the optimiser chooses), or ``"free"`` (simultaneous
    coupling: the optimiser chooses the equipment's initial state too, as a periodic motion needs).
    ``periodic``: a :class:`Periodic` that ties the final state to the initial one.  ``joint_limits`` (lower, upper) and
    ``torque_limits`` (symmetric bound) override the model's, by coordinate.
    """

    system: System
    horizon: float
    objectives: tuple[Objective, ...]
    initial: StateTarget | None = None
    final: StateTarget | None = None
    waypoints: tuple[StateTarget, ...] = ()
    joint_limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    torque_limits: Mapping[str, float] = field(default_factory=dict)
    equipment_initial: str | Mapping[str, EquipmentState] = "default"
    name: str = "prediction"
    path_constraints: tuple = ()  # PathConstraint rows (.constraints): ground contact, site targets
    contacts: object = None  # PointContacts (.point_contact): contact forces as decision variables
    periodic: Periodic | None = None

    def __post_init__(self):
        object.__setattr__(self, "horizon", float(self.horizon))
        object.__setattr__(self, "objectives", tuple(self.objectives))
        object.__setattr__(self, "waypoints", tuple(self.waypoints))
        object.__setattr__(self, "path_constraints", tuple(self.path_constraints))
        object.__setattr__(self, "joint_limits", {k: (float(v[0]), float(v[1])) for k, v in dict(self.joint_limits).items()})
        object.__setattr__(self, "torque_limits", {k: float(v) for k, v in dict(self.torque_limits).items()})
        problems = self.problems()
        if problems:
            raise InvalidProblemError(problems, source=f"prediction '{self.name}'")

    # -- names -------------------------------------------------------------
    @property
    def coordinates(self) -> tuple[str, ...]:
        """The body's coordinates (actuated), in model order."""
        return self.system.primary.coordinate_names

    @property
    def rotational(self) -> tuple[bool, ...]:
        return tuple(j.kind == "revolute" for j in self.system.primary.coordinate_joints)

    def targets(self) -> list[StateTarget]:
        out = [] if self.initial is None else [self.initial]
        out += list(self.waypoints)
        return out + ([] if self.final is None else [self.final])

    @property
    def all_path_constraints(self) -> tuple:
        """``path_constraints`` and, last, the contact points' own rows."""
        return self.path_constraints + (() if self.contacts is None else (self.contacts,))

    # -- resolved limits -----------------------------------------------------
    def q_limits(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for j in self.system.primary.coordinate_joints:
            if j.name in self.joint_limits:
                a, b = self.joint_limits[j.name]
            elif np.isfinite(j.lower) or np.isfinite(j.upper) or j.kind != "revolute":
                a, b = j.lower, j.upper
            else:
                a, b = -np.pi, np.pi
            lo.append(a), hi.append(b)
        return np.array(lo), np.array(hi)

    def tau_limits(self) -> np.ndarray:
        """Per body coordinate, the symmetric torque bound (``inf`` where none)."""
        return np.array([self.torque_limits.get(j.name, j.effort_limit) for j in self.system.primary.coordinate_joints])

    # -- validation -----------------------------------------------------------
    def problems(self) -> list[str]:
        p: list[str] = []
        T = self.horizon
        names = set(self.coordinates)
        if not (np.isfinite(T) and T > 0):
            p.append(f"horizon: must be a finite number > 0, got {T}")
            T = np.inf
        if not self.objectives:
            p.append("objectives: at least one objective is needed")
        tl = {n: lim for n, lim in zip(self.coordinates, self.tau_limits())}
        for obj in self.objectives:
            p += obj.problems(self.coordinates, tl, T)
        for where, tgt, t_expected in self._labelled_targets():
            if t_expected is not None and abs(tgt.time - t_expected) > 1e-12 * max(1.0, abs(t_expected)):
                p.append(f"{where}.time: must be {t_expected} s, got {tgt.time}")
            if not (np.isfinite(tgt.time) and 0 <= tgt.time <= T * (1 + 1e-12)):
                p.append(f"{where}.time: {tgt.time} s lies outside the horizon [0, {self.horizon}] s")
            if not tgt.q and not tgt.v:
                p.append(f"{where}: prescribes neither q nor v")
            for kind, d in (("q", tgt.q), ("v", tgt.v)):
                for k, x in d.items():
                    if k not in names:
                        p.append(f"{where}.{kind}.{k}: no body coordinate '{k}' (have {', '.join(self.coordinates)})")
                    if not np.isfinite(x):
                        p.append(f"{where}.{kind}.{k}: non-finite value {x}")
        seen: dict[tuple, float] = {}
        for where, tgt, _ in self._labelled_targets():
            for kind, d in (("q", tgt.q), ("v", tgt.v)):
                for k, x in d.items():
                    key = (kind, k, round(tgt.time, 12))
                    if key in seen and seen[key] != x:
                        p.append(f"{where}.{kind}.{k}: conflicts with another target at t = {tgt.time} s "
                                 f"({seen[key]} vs {x})")
                    seen[key] = x
        for k, (a, b) in self.joint_limits.items():
            if k not in names:
                p.append(f"joint_limits.{k}: no body coordinate '{k}'")
            if not a < b:
                p.append(f"joint_limits.{k}: lower {a} must be below upper {b}")
        for k, s in self.torque_limits.items():
            if k not in names:
                p.append(f"torque_limits.{k}: no body coordinate '{k}'")
            if not s > 0:
                p.append(f"torque_limits.{k}: must be > 0, got {s}")
        lo, hi = self.q_limits()
        for where, tgt, _ in self._labelled_targets():
            for k, x in tgt.q.items():
                if k in names:
                    i = self.coordinates.index(k)
                    if not lo[i] <= x <= hi[i]:
                        p.append(f"{where}.q.{k}: {x} lies outside the joint limits [{lo[i]}, {hi[i]}]")
        p += self._equipment_problems()
        if self.periodic is not None:
            p += self.periodic.problems(set(self.system.coordinate_names))
        for c in self.all_path_constraints:
            p += c.problems(self)
        return p

    def _labelled_targets(self):
        if self.initial is not None:
            yield "initial", self.initial, 0.0
        for i, w in enumerate(self.waypoints):
            yield f"waypoints[{i}]", w, None
        if self.final is not None:
            yield "final", self.final, self.horizon

    def _equipment_problems(self) -> list[str]:
        ei = self.equipment_initial
        items = {e.name: e for e in self.system.equipment}
        if isinstance(ei, str):
            if ei not in EQUIPMENT_START:
                return [f"equipment_initial: '{ei}' is not one of {', '.join(EQUIPMENT_START)} or a mapping"]
            if ei == "equilibrium" and items:
                missing = [c for c in self.coordinates if self.initial is None or c not in self.initial.q]
                if missing:
                    return [f"equipment_initial: 'equilibrium' needs the initial q of every body coordinate; "
                            f"missing {', '.join(missing)}"]
            return []
        out = []
        for name, st in dict(ei).items():
            if name not in items:
                out.append(f"equipment_initial.{name}: no equipment '{name}' (have {', '.join(items) or 'none'})")
                continue
            nq = items[name].nq
            if len(st.q) != nq or len(st.v) != nq:
                out.append(f"equipment_initial.{name}: needs {nq} values for q and for v")
            elif not np.all(np.isfinite(st.q + st.v)):
                out.append(f"equipment_initial.{name}: non-finite value")
        return out

    # -- the equipment's initial state ---------------------------------------------
    def equipment_x0(self) -> dict[str, np.ndarray]:
        """Each item's initial ``[q_e; v_e]``."""
        ei = self.equipment_initial
        out = {e.name: e.initial_state() for e in self.system.equipment}
        if isinstance(ei, str):
            if ei == "equilibrium":
                out.update(static_equilibrium(self.system, [self.initial.q[c] for c in self.coordinates]))
            return out
        for name, st in dict(ei).items():
            out[name] = np.r_[st.q, st.v]
        return out


def equipment_state_from(system: System, x0) -> dict[str, EquipmentState]:
    """Each item's state inside an assembled ``x0 = [q; v]``."""
    x0 = np.asarray(x0, float)
    n = system.nq
    out = {}
    for e in system.equipment:
        s = system.equipment_slice(e.name)
        out[e.name] = EquipmentState(tuple(x0[s]), tuple(x0[n + s.start:n + s.stop]))
    return out
