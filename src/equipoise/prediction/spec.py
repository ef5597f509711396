"""Prediction problem files (YAML): schema, validation, and the objects they describe.

A file reads plain YAML only (safe types, nesting and expanded size bounded:
:func:`equipoise.scenario.yamlread.read_yaml`), is checked against a pydantic schema
(unknown keys are errors) and then against the system it names; every
problem of a stage is reported at once in one
:class:`~equipoise.prediction.problem.InvalidProblemError`.  Example::

    name: lift
    system: {case: two-link-smd, variant: vertical}   # or {scenario: arm.yaml} (relative to this file)
    horizon: 0.9
    objectives:
      - {kind: effort, weight: 1.0}                   # normalized: true divides by the torque limits
      - {kind: track, file: mocap.sto, coordinates: [theta1, theta2], weight: 1.0}
    constraints:
      initial: {q: {theta1: -1.5707963, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}   # or: system
      final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}
      waypoints: [{time: 0.45, q: {theta2: 1.0}}]
      joint_limits: {theta2: [-3.1415927, 3.1415927]}
      torque_limits: {theta1: 60.0}
      equipment_initial: equilibrium                  # default | equilibrium | rest | {smd: {q: [0.0], v: [0.0]}}
      ground: {friction: 0.8}                         # a foot-fixed body stands on the floor (.contact)
      sites: [{site: hand, time: 0.0, position: {x: 0.35, y: 0.2}}]   # task-space targets at node times
      site_heights: [{site: head_top, above: 0.8}]    # at every sample, or only at times: [0.3]
      site_ahead: [{site: hand, of: pelvis_belt, by: 0.15}]   # x_hand - x_belt >= 0.15 m at every sample
      still: [0.0]                                    # every body acceleration zero at these times
      limits_at_every_sample: true                    # joint_limits at midpoints too; max_rate: 8.0 bounds |v|
      contacts: {sites: [heel_r, toe_r], unactuated: [pelvis_tx, pelvis_ty, pelvis_tilt], friction: 0.8}
      periodic: {swap: [[hip_r, hip_l]], shift: {pelvis_tx: 0.66}}   # x(T) = x(0), legs swapped, moved on
    transcription: {kind: hermite-simpson, intervals: 100}   # trapezoidal; bspline (control_points)
    guess: {file: states.csv}                         # or {kind: walking-step}; default: interpolated
    coupling: {kind: simultaneous}                    # staggered: relaxation, omega, exchange, tol, ...
    starts: 1
    seed: 0
    solver: {tol: 1.0e-10, max_iter: 1000}

``initial: system`` takes the start state (body and equipment) from the
case or scenario.  ``contacts`` are point contacts whose forces are decision
variables (:class:`~equipoise.prediction.point_contact.PointContacts`, a
floating base's stance foot), ``periodic`` ties the final state to the initial
one (:class:`~equipoise.prediction.problem.Periodic`; each ``swap`` pair is
exchanged both ways).  ``guess`` starts the solver from a result file (a
previous run's ``states.csv``, ``.h5`` or ``.sto``) or from the walking step's
mirrored stance (:func:`~equipoise.prediction.walk_task.step_guess`), instead of
the interpolated guess and its coarse exploration.  File paths are relative
to the problem file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Mapping, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from equipoise.prediction.bspline import BSpline
from equipoise.prediction.collocation import HermiteSimpson, Trapezoidal
from equipoise.prediction.coupling import Coupling, Simultaneous, Staggered
from equipoise.prediction.mocap import MotionFileError, read_motion
from equipoise.prediction.constraints import CoordinateRange, SiteAhead, SiteHeight, SitePosition, StillAt
from equipoise.prediction.contact import GroundContact
from equipoise.prediction.objectives import Acceleration, Effort, Objective, Tracking
from equipoise.prediction.point_contact import PointContacts
from equipoise.prediction.problem import (EquipmentState, InvalidProblemError, Periodic, PredictionProblem, StateTarget,
                                          equipment_state_from)
from equipoise.errors import EquilibriumError
from equipoise.prediction.solve import SolverOptions
from equipoise.prediction.transcription import Transcription
from equipoise.scenario.yamlread import read_text, read_yaml, yaml_problem


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SystemRef(_Strict):
    case: str | None = None
    variant: str | None = None
    scenario: str | None = None


class EffortSpec(_Strict):
    kind: Literal["effort"]
    weight: float = 1.0
    normalized: bool = False


class AccelerationSpec(_Strict):
    kind: Literal["acceleration"]
    weight: float = 1e-3
    coordinates: list[str] | None = None  # default: every body coordinate


class GroundSpec(_Strict):
    friction: float = 0.8
    min_normal: float = 0.0
    cop_margin: float = 0.0
    heel: str = "heel"
    toe: str = "toe"


class SiteTargetSpec(_Strict):
    site: str
    time: float
    position: dict[str, float]
    tolerance: float = 0.0


class SiteHeightSpec(_Strict):
    site: str
    above: float
    times: list[float] | None = None


class SiteAheadSpec(_Strict):
    site: str
    of: str
    by: float = 0.0


class TrackSpec(_Strict):
    kind: Literal["track"]
    file: str
    coordinates: list[str] | None = None
    weight: float = 1.0


class TargetSpec(_Strict):
    time: float | None = None
    q: dict[str, float] = Field(default_factory=dict)
    v: dict[str, float] = Field(default_factory=dict)


class EquipmentStateSpec(_Strict):
    q: list[float]
    v: list[float]


class ContactsSpec(_Strict):
    sites: list[str] = Field(min_length=1)
    unactuated: list[str] = Field(default_factory=lambda: ["pelvis_tx", "pelvis_ty", "pelvis_tilt"])
    friction: float = 0.8


class PeriodicSpec(_Strict):
    swap: list[tuple[str, str]] = Field(default_factory=list)
    shift: dict[str, float] = Field(default_factory=dict)


class GuessSpec(_Strict):
    kind: Literal["file", "walking-step"] = "file"
    file: str | None = None


class ConstraintSpec(_Strict):
    initial: Union[TargetSpec, Literal["system"], None] = None
    final: TargetSpec | None = None
    waypoints: list[TargetSpec] = Field(default_factory=list)
    joint_limits: dict[str, tuple[float, float]] = Field(default_factory=dict)
    torque_limits: dict[str, float] = Field(default_factory=dict)
    equipment_initial: Union[Literal["default", "equilibrium", "rest", "free"], dict[str, EquipmentStateSpec]] = "default"
    ground: GroundSpec | None = None
    sites: list[SiteTargetSpec] = Field(default_factory=list)
    site_heights: list[SiteHeightSpec] = Field(default_factory=list)
    site_ahead: list[SiteAheadSpec] = Field(default_factory=list)
    still: list[float] = Field(default_factory=list)
    limits_at_every_sample: bool = False
    max_rate: float | None = None
    contacts: ContactsSpec | None = None
    periodic: PeriodicSpec | None = None


class TranscriptionSpec(_Strict):
    kind: Literal["hermite-simpson", "trapezoidal", "bspline"] = "hermite-simpson"
    intervals: int | None = None
    control_points: int | None = None
    interpolate_controls: bool = False  # hermite-simpson: midpoint controls the mean of their nodes


class CouplingSpec(_Strict):
    kind: Literal["simultaneous", "staggered"] = "simultaneous"
    relaxation: Literal["none", "fixed", "aitken"] | None = None
    omega: float | None = None
    exchange: Literal["wrench", "state"] | None = None
    initial_wrench: Literal["zero", "guess"] | None = None
    tol: float | None = None
    max_iterations: int | None = None
    substeps: int | None = None


class SolverSpec(_Strict):
    tol: float = 1e-10
    max_iter: int = 1000
    print_level: int = 0


class PredictionDocument(_Strict):
    name: str = "prediction"
    system: SystemRef
    horizon: float
    objectives: list[Union[EffortSpec, AccelerationSpec, TrackSpec]] = Field(min_length=1)
    constraints: ConstraintSpec = Field(default_factory=ConstraintSpec)
    transcription: TranscriptionSpec = Field(default_factory=TranscriptionSpec)
    coupling: CouplingSpec = Field(default_factory=CouplingSpec)
    guess: GuessSpec | None = None
    starts: int = 1
    seed: int = 0
    solver: SolverSpec = Field(default_factory=SolverSpec)


@dataclass(frozen=True, eq=False)
class PredictionSpec:
    """A loaded problem file: the problem and how to solve it."""

    problem: PredictionProblem
    transcription: Transcription
    coupling: Coupling
    starts: int
    seed: int
    solver: SolverOptions
    case: str | None
    variant: str | None
    x0: np.ndarray
    guess: Any = None  # a Trajectory to start from, or None (the interpolated guess, explored)


def is_prediction_file(path: str | Path) -> bool:
    """Whether a YAML file is a prediction problem (it has ``objectives``), not a scenario."""
    try:
        doc, _ = read_yaml(read_text(path), source=str(path))
    except (OSError, yaml.YAMLError, UnicodeDecodeError, InvalidProblemError, ValueError):
        return False
    return isinstance(doc, dict) and "objectives" in doc


def _pydantic_problems(exc: ValidationError) -> list[str]:
    out = []
    for e in exc.errors():
        loc = ".".join(str(x) for x in e["loc"] if not (isinstance(x, str) and x.endswith("Spec")))
        out.append(f"{loc or '(document)'}: {e['msg']}")
    return out


def _system(ref: SystemRef, base: Path, problems: list[str]):
    if (ref.case is None) == (ref.scenario is None):
        problems.append("system: give exactly one of 'case' or 'scenario'")
        return None
    if ref.case is not None:
        from equipoise.cases import get_case

        try:
            c = get_case(ref.case, ref.variant)
        except KeyError as exc:
            problems.append(f"system.case: {exc.args[0]}")
            return None
        return c.system, c.x0
    if ref.variant is not None:
        problems.append("system.variant: applies to built-in cases only")
    try:
        from equipoise.scenario.loader import load_scenario
    except ImportError:
        problems.append("system.scenario: scenario files need equipoise.scenario.loader, which is not installed")
        return None
    sc = load_scenario(base / ref.scenario)
    return sc.system, sc.x0


def _target(t: TargetSpec, time: float) -> StateTarget:
    return StateTarget(time if t.time is None else t.time, t.q, t.v)


def build(doc: PredictionDocument, *, base: Path = Path("."), source: str = "prediction") -> PredictionSpec:
    """The objects a validated document describes (raises :class:`InvalidProblemError`)."""
    problems: list[str] = []
    sx = _system(doc.system, base, problems)
    objectives: list[Objective] = []
    for i, o in enumerate(doc.objectives):
        if isinstance(o, EffortSpec):
            objectives.append(Effort(o.weight, o.normalized))
            continue
        if isinstance(o, AccelerationSpec):
            objectives.append(Acceleration(o.weight) if o.coordinates is None else
                              Acceleration(o.weight, label=f"acceleration[{i}]", coordinates=tuple(o.coordinates)))
            continue
        try:
            data = read_motion(base / o.file)
        except (FileNotFoundError, MotionFileError) as exc:
            problems.append(f"objectives[{i}].file: {exc}")
            continue
        objectives.append(Tracking(data, tuple(o.coordinates) if o.coordinates else None, o.weight))
    try:
        transcription = _transcription(doc.transcription)
        coupling = _coupling(doc.coupling)
        solver = SolverOptions(tol=doc.solver.tol, max_iter=doc.solver.max_iter, print_level=doc.solver.print_level)
    except ValueError as exc:
        problems.append(str(exc))
    problems += [f"constraints.waypoints[{i}].time: required" for i, w in enumerate(doc.constraints.waypoints)
                 if w.time is None]
    if doc.starts < 1:
        problems.append(f"starts: must be >= 1, got {doc.starts}")
    if problems or sx is None:
        raise InvalidProblemError(problems, source=source)
    system, x0 = sx
    c = doc.constraints
    equipment_initial: Any = c.equipment_initial
    if c.initial == "system":
        m, n = system.primary.nq, system.nq
        names = system.primary.coordinate_names
        initial = StateTarget(0.0, dict(zip(names, x0[:m])), dict(zip(names, x0[n:n + m])))
        if c.equipment_initial == "default":
            equipment_initial = equipment_state_from(system, x0)
    else:
        initial = None if c.initial is None else _target(c.initial, 0.0)
    if isinstance(equipment_initial, Mapping):
        equipment_initial = {k: v if isinstance(v, EquipmentState) else EquipmentState(v.q, v.v)
                             for k, v in equipment_initial.items()}
    contacts = None if c.contacts is None else PointContacts(
        tuple(c.contacts.sites), unactuated=tuple(c.contacts.unactuated), friction=c.contacts.friction)
    periodic = None
    if c.periodic is not None:
        have = set(system.coordinate_names)
        bad = [f"constraints.periodic.swap[{i}]: no coordinate '{x}'" for i, pair in enumerate(c.periodic.swap)
               for x in pair if x not in have]
        bad += [f"constraints.periodic.shift.{k}: no coordinate '{k}'" for k in c.periodic.shift if k not in have]
        if bad:  # named here once, as the file says it
            raise InvalidProblemError(bad, source=source)
        swap = {}
        for a, b in c.periodic.swap:
            swap[a], swap[b] = b, a
        periodic = Periodic(swap, c.periodic.shift)
    try:
        problem = PredictionProblem(
            system, doc.horizon, tuple(objectives), initial=initial, path_constraints=_path_constraints(c, system),
            final=None if c.final is None else _target(c.final, doc.horizon),
            waypoints=tuple(_target(w, np.nan) for w in c.waypoints), joint_limits=c.joint_limits,
            torque_limits=c.torque_limits, equipment_initial=equipment_initial, name=doc.name,
            contacts=contacts, periodic=periodic)
    except InvalidProblemError as exc:  # name the file, not the problem object
        raise InvalidProblemError(exc.problems, source=source) from None
    if equipment_initial == "equilibrium":  # found now, so that a failure names the file and key
        try:
            problem.equipment_x0()
        except EquilibriumError as exc:
            raise InvalidProblemError([f"constraints.equipment_initial: {exc}"], source=source) from None
    guess = None if doc.guess is None else _guess(doc.guess, problem, base, source)
    return PredictionSpec(problem, transcription, coupling, doc.starts, doc.seed, solver, doc.system.case,
                          doc.system.variant, x0, guess)


def _guess(g: GuessSpec, problem: PredictionProblem, base: Path, source: str):
    """The start trajectory ``guess`` names, checked against the problem's coordinates now."""
    from equipoise.results.trajectory import Trajectory

    if g.kind == "walking-step":
        if g.file is not None:
            raise InvalidProblemError(["guess.file: applies to kind: file only"], source=source)
        needed = ("pelvis_tx", "pelvis_ty", "hip_r", "ankle_r", "hip_l", "ankle_l", "knee_r", "knee_l")
        names = problem.system.primary.coordinate_names
        missing = [c for c in needed if c not in names]
        if missing or problem.contacts is None or problem.periodic is None:
            why = (f"the body has no {', '.join(missing)}" if missing
                   else "it needs constraints.contacts and constraints.periodic")
            raise InvalidProblemError([f"guess.kind: walking-step is for a two-legged floating body's step; {why}"],
                                      source=source)
        from equipoise.prediction.walk_task import step_guess

        return step_guess(problem)
    if g.file is None:
        raise InvalidProblemError(["guess.file: required for kind: file"], source=source)
    try:
        traj = Trajectory.load(base / g.file)
    except (OSError, ValueError) as exc:
        raise InvalidProblemError([f"guess.file: {exc}"], source=source) from None
    missing = [c for c in problem.system.coordinate_names if c not in traj]
    if missing:
        raise InvalidProblemError([f"guess.file: {g.file} has no column for {', '.join(missing)}"], source=source)
    return traj


def _path_constraints(c: ConstraintSpec, system) -> tuple:
    """The path constraints of ``constraints`` (ground contact, site targets and heights, stillness, limits)."""
    out = []
    if c.ground is not None:
        out.append(GroundContact(**c.ground.model_dump()))
    out += [SitePosition(s.site, s.time, s.position, s.tolerance, label=f"sites[{i}]") for i, s in enumerate(c.sites)]
    out += [SiteHeight(s.site, s.above, label=f"site_heights[{i}]", times=None if s.times is None else tuple(s.times))
            for i, s in enumerate(c.site_heights)]
    out += [SiteAhead(s.site, s.of, s.by, label=f"site_ahead[{i}]") for i, s in enumerate(c.site_ahead)]
    out += [StillAt(t, label=f"still[{i}]") for i, t in enumerate(c.still)]
    if c.limits_at_every_sample or c.max_rate is not None:
        limits = {k: tuple(v) for k, v in c.joint_limits.items()} if c.limits_at_every_sample else {}
        rates = () if c.max_rate is None else tuple(system.primary.coordinate_names)
        out.append(CoordinateRange(limits, max_rate=np.inf if c.max_rate is None else c.max_rate,
                                   rate_coordinates=rates, label="limits_at_every_sample"))
    return tuple(out)


def _transcription(t: TranscriptionSpec) -> Transcription:
    if t.kind == "bspline":
        kw = {k: v for k, v in (("intervals", t.intervals), ("control_points", t.control_points)) if v is not None}
        return BSpline(**kw)
    if t.control_points is not None:
        raise ValueError(f"transcription.control_points: applies to bspline only, not {t.kind}")
    if t.interpolate_controls and t.kind != "hermite-simpson":
        raise ValueError(f"transcription.interpolate_controls: applies to hermite-simpson only, not {t.kind}")
    kw = {} if t.intervals is None else {"intervals": t.intervals}
    if t.kind == "hermite-simpson":
        return HermiteSimpson(**kw, interpolate_controls=t.interpolate_controls)
    return Trapezoidal(**kw)


def _coupling(c: CouplingSpec) -> Coupling:
    opts = {k: v for k, v in c.model_dump().items() if k != "kind" and v is not None}
    if c.kind == "simultaneous":
        if opts:
            raise ValueError(f"coupling: {', '.join(opts)} apply to staggered coupling only")
        return Simultaneous()
    return Staggered(**opts)


def load_prediction(path: str | Path) -> PredictionSpec:
    """Read, validate and build the prediction problem file at ``path``."""
    path = Path(path)
    try:
        doc, _ = read_yaml(read_text(path, error=InvalidProblemError), source=str(path), error=InvalidProblemError)
    except yaml.YAMLError as exc:
        raise InvalidProblemError([yaml_problem(exc, str(path))], source=str(path)) from None
    if not isinstance(doc, dict):
        raise InvalidProblemError(["(document): a prediction file is a mapping"], source=str(path))
    try:
        parsed = PredictionDocument.model_validate(doc)
    except ValidationError as exc:
        raise InvalidProblemError(_pydantic_problems(exc), source=str(path)) from None
    return build(parsed, base=path.parent, source=str(path))
