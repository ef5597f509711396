"""Design problem files: a prediction problem file with a ``design`` section.

::

    name: lift
    system: {scenario: ../scenarios/two_link_smd.yaml}
    ...                                   # the prediction problem, as for `equipoise predict`
    design:
      parameters: [smd.mass, smd.k, smd.c, smd.site_x, duration]   # sensitivities of the optimum to these
      codesign: {smd.k: [100, 5000], smd.c: [1, 200]}      # optimise these with the motion (optional)
      front: {second: "peak:smd.r_ddot", points: 7, fraction: 0.3}   # or {second: smd.mass, values: [...]}

Every problem is reported at once, as ``design.<key>: ...`` in one
:class:`~equipoise.errors.InvalidProblemError` naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from equipoise.errors import InputError, InvalidProblemError
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.spec import PredictionDocument, PredictionSpec, _pydantic_problems, build
from equipoise.scenario.yamlread import read_text, read_yaml, yaml_problem
from equipoise.design.codesign import check_bounds
from equipoise.design.duration import DURATION
from equipoise.design.pareto import column_index
from equipoise.design.parameters import resolve


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FrontSpec(_Strict):
    second: str
    points: int = 7
    fraction: float = 0.3
    values: list[float] | None = None


class DesignSection(_Strict):
    parameters: list[str] = Field(default_factory=list)
    codesign: dict[str, list[float]] = Field(default_factory=dict)
    front: FrontSpec | None = None


@dataclass(frozen=True, eq=False)
class DesignSpec:
    """A loaded design file: the prediction (:class:`PredictionSpec`) and what to ask of it."""

    prediction: PredictionSpec
    parameters: tuple[str, ...]
    codesign: dict
    front: FrontSpec | None
    source: str


def load_design(path: str | Path) -> DesignSpec:
    """Read, validate and build the design file at ``path``."""
    path = Path(path)
    src = str(path)
    try:
        doc, _ = read_yaml(read_text(path, error=InvalidProblemError), source=src, error=InvalidProblemError)
    except yaml.YAMLError as exc:
        raise InvalidProblemError([yaml_problem(exc, src)], source=src) from None
    if not isinstance(doc, dict):
        raise InvalidProblemError(["(document): a design file is a mapping"], source=src)
    doc = dict(doc)
    if "design" not in doc:
        raise InvalidProblemError(["design: missing (the parameters, co-design bounds and front to compute)"],
                                  source=src)
    section = doc.pop("design")
    problems = []
    try:
        design = DesignSection.model_validate(section)
    except ValidationError as exc:
        problems += [f"design.{p}" for p in _pydantic_problems(exc)]
        design = None
    try:
        parsed = PredictionDocument.model_validate(doc)
    except ValidationError as exc:
        raise InvalidProblemError(_pydantic_problems(exc) + problems, source=src) from None
    if problems:
        raise InvalidProblemError(problems, source=src)
    pred = build(parsed, base=path.parent, source=src)
    system = pred.problem.system
    if not isinstance(pred.coupling, Simultaneous):
        problems.append("coupling: a design study needs simultaneous coupling (the design enters the equipment's "
                        "dynamics inside the NLP)")
    if not (design.parameters or design.codesign or design.front):
        problems.append("design: asks for nothing (give parameters, codesign or front)")
    for what, fn in (("parameters", lambda: resolve(system, design.parameters, where="design.parameters",
                                                    skip=(DURATION,))),
                     ("codesign", lambda: check_bounds(resolve(system, list(design.codesign), where="design.codesign"),
                                                       design.codesign, where="design.codesign"))):
        try:
            fn()
        except InputError as exc:
            problems.append(str(exc))
    f = design.front
    if f is not None:
        if f.second.startswith("peak:"):
            if f.values is not None:
                problems.append("design.front.values: a peak front runs from the unconstrained peak down to "
                                "fraction of it; give points and fraction instead")
            if not 0 < f.fraction < 1:
                problems.append(f"design.front.fraction: must lie in (0, 1), got {f.fraction}")
            if f.points < 2:
                problems.append(f"design.front.points: must be >= 2, got {f.points}")
            try:
                column_index(system.coordinate_names, system.primary.nq,
                             pred.transcription.torques_are_variables, f.second[5:])
            except InputError as exc:
                problems.append(f"design.front.{exc}")
        else:
            try:
                resolve(system, [f.second], where="design.front.second")
            except InputError as exc:
                problems.append(str(exc))
            if not f.values or len(f.values) < 2:
                problems.append("design.front.values: a parameter front needs at least two values to hold it at")
    if problems:
        raise InvalidProblemError(problems, source=src)
    return DesignSpec(pred, tuple(design.parameters), {k: tuple(v) for k, v in design.codesign.items()}, f, src)
