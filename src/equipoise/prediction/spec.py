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
      site_heights: [{site: head_top, above: 0.8}]    # at every sample
      site_ahead: [{site: hand, of: pelvis_belt, by: 0.15}]   # x_hand - x_belt >= 0.15 m at every sample
      still: [0.0]                                    # every body acceleration zero at these times
      limits_at_every_sample: true                    # joint_limits at midpoints too; max_rate: 8.0 bounds |v|
    transcription: {kind: hermite-simpson, intervals: 100}   # trapezoidal; bspline (control_points)
    coupling: {kind: simultaneous}                    # staggered: relaxation, omega, exchange, tol, ...
    starts: 1
    seed: 0
    solver: {tol: 1.0e-10, max_iter: 1000}

``initial: system`` takes the start state (body and equipment) from the
case or scenario.  File paths are relative to the problem file.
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
from equipoise.prediction.problem import EquipmentState, InvalidProblemError, PredictionProblem, StateTarget, equipment_state_from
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


class ConstraintSpec(_Strict):
    initial: Union[TargetSpec, Literal["system"], None] = None
    final: TargetSpec | None = None
    waypoints: list[TargetSpec] = Field(default_factory=list)
    joint_limits: dict[str, tuple[float, float]] = Field(default_factory=dict)
    torque_limits: dict[str, float] = Field(default_factory=dict)
    equipment_initial: Union[Literal["default", "equilibrium", "rest"], dict[str, EquipmentStateSpec]] = "default"
    ground: GroundSpec | None = None
    sites: list[SiteTargetSpec] = Field(default_factory=list)
    site_heights: list[SiteHeightSpec] = Field(default_factory=list)
    site_ahead: list[SiteAheadSpec] = Field(default_factory=list)
    still: list[float] = Field(default_factory=list)
    limits_at_every_sample: bool = False
    max_rate: float | None = None


class TranscriptionSpec(_Strict):
    kind: Literal["hermite-simpson", "trapezoidal", "bspline"] = "hermite-simpson"
    intervals: int | None = None
    control_points: int | None = None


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
            objectives.append(Acceleration(o.weight))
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
    problem = PredictionProblem(
        system, doc.horizon, tuple(objectives), initial=initial, path_constraints=_path_constraints(c, system),
        final=None if c.final is None else _target(c.final, doc.horizon),
        waypoints=tuple(_target(w, np.nan) for w in c.waypoints), joint_limits=c.joint_limits,
        torque_limits=c.torque_limits, equipment_initial=equipment_initial, name=doc.name)
    if equipment_initial == "equilibrium":  # found now, so that a failure names the file and key
        try:
            problem.equipment_x0()
        except EquilibriumError as exc:
            raise InvalidProblemError([f"constraints.equipment_initial: {exc}"], source=source) from None
    return PredictionSpec(problem, transcription, coupling, doc.starts, doc.seed, solver, doc.system.case,
                          doc.system.variant, x0)


def _path_constraints(c: ConstraintSpec, system) -> tuple:
    """The path constraints of ``constraints`` (ground contact, site targets and heights, stillness, limits)."""
    out = []
    if c.ground is not None:
        out.append(GroundContact(**c.ground.model_dump()))
    out += [SitePosition(s.site, s.time, s.position, s.tolerance, label=f"sites[{i}]") for i, s in enumerate(c.sites)]
    out += [SiteHeight(s.site, s.above, label=f"site_heights[{i}]") for i, s in enumerate(c.site_heights)]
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
    cls = HermiteSimpson if t.kind == "hermite-simpson" else Trapezoidal
    return cls(**({} if t.intervals is None else {"intervals": t.intervals}))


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
