"""A sweep specification: a base case, scenario or prediction, the parameters and their ranges, the mode, the outputs.

A spec file (YAML, loaded safely like a scenario file) reads::

    name: smd-design
    base: {case: two-link-smd, variant: horizontal}   # or {scenario: FILE} or {task: lift} or {problem: FILE}
    mode: simulate                                    # simulate | cosimulate | predict
    options: {t_end: 3.0, dt: 0.001, method: rk4}     # the mode's options (scheme: for cosimulate)
    parameters:
      smd.k: {range: [500, 2000], count: 4}           # count values, linear (or scale: log)
      smd.c: {values: [10, 30, 50]}
    sampling: grid                                    # grid | random | lhs | table
    outputs: [max_abs:smd.r, peak_force:smd, final:theta1]
    batch: 64                                         # variants per task

``grid`` takes the product of every parameter's values; ``random`` and ``lhs``
(Latin hypercube) draw ``count`` variants inside each parameter's ``range``
from ``seed``; ``table`` takes ``values`` as columns of equal length, one
variant per row.  Parameters are ``<item>.<parameter>`` of the base system's
equipment (``smd.k``, ``pack.mass``, ``pend.length``, ...).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from equipoise.errors import InputError

MODES = ("simulate", "cosimulate", "predict")
SAMPLINGS = ("grid", "random", "lhs", "table")
OUTPUT_KINDS = {
    "max_abs": "the largest |value| of a column over the run (e.g. max_abs:smd.r)",
    "final": "a column's last value (e.g. final:theta1)",
    "rms": "a column's root mean square over the samples (e.g. rms:smd.r)",
    "peak_force": "the largest |force| an item exerts on the body, N (e.g. peak_force:smd)",
    "peak_moment": "the largest |moment| an item exerts on the body, N·m (e.g. peak_moment:pack)",
    "objective": "a prediction's optimal objective",
    "peak_tau": "a prediction's largest |torque| at a joint, N·m (e.g. peak_tau:theta1)",
    "energy_error": "a simulation's largest relative energy-balance error",
}
MAX_VARIANTS = 10_000_000
MAX_SPEC_BYTES = 1 << 20


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParameterSpec(_Strict):
    values: list[float] | None = None
    range: tuple[float, float] | None = None
    count: int | None = Field(default=None, ge=1)
    scale: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _one_form(self):
        if (self.values is None) == (self.range is None):
            raise ValueError("give either values: [...] or range: [low, high]")
        if self.values is not None and (not self.values or not all(np.isfinite(self.values))):
            raise ValueError("values must be a non-empty list of finite numbers")
        if self.range is not None:
            lo, hi = self.range
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise ValueError(f"range must be two finite numbers, low < high; got {list(self.range)}")
            if self.scale == "log" and lo <= 0:
                raise ValueError("a log range needs low > 0")
        return self

    def grid_values(self) -> np.ndarray:
        if self.values is not None:
            return np.asarray(self.values, float)
        if self.count is None:
            raise ValueError("a range needs count: N for grid sampling")
        lo, hi = self.range
        if self.scale == "log":
            return np.geomspace(lo, hi, self.count)
        return np.linspace(lo, hi, self.count)


class BaseSpec(_Strict):
    case: str | None = None
    variant: str | None = None
    scenario: str | None = None
    task: Literal["lift", "free-fall"] | None = None
    problem: str | None = None

    @model_validator(mode="after")
    def _one_base(self):
        given = [k for k in ("case", "scenario", "task", "problem") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("name exactly one of case, scenario, task or problem")
        if self.variant is not None and self.case is None and self.task != "free-fall":
            raise ValueError("variant applies to a built-in case (or the free-fall task) only")
        return self


class SweepSpec(_Strict):
    name: str = "sweep"
    base: BaseSpec
    mode: Literal["simulate", "cosimulate", "predict"]
    options: dict[str, Union[float, int, str]] = Field(default_factory=dict)
    parameters: dict[str, ParameterSpec]
    sampling: Literal["grid", "random", "lhs", "table"] = "grid"
    count: int | None = Field(default=None, ge=1)
    seed: int = 0
    outputs: list[str] = Field(min_length=1)
    batch: int = Field(default=32, ge=1, le=100_000)
    keep_trajectories: bool = False

    @field_validator("parameters")
    @classmethod
    def _names(cls, v):
        if not v:
            raise ValueError("name at least one parameter")
        for name in v:
            item, dot, par = name.partition(".")
            if not (item and dot and par):
                raise ValueError(f"parameter '{name}' must read <item>.<parameter>, e.g. smd.k")
        return v

    @field_validator("outputs")
    @classmethod
    def _outputs(cls, v):
        for out in v:
            kind, _, arg = out.partition(":")
            if kind not in OUTPUT_KINDS:
                raise ValueError(f"unknown output '{out}'; kinds: {', '.join(OUTPUT_KINDS)}")
            needs_arg = kind not in ("objective", "energy_error")
            if needs_arg != bool(arg):
                raise ValueError(f"output '{out}': {OUTPUT_KINDS[kind]}")
        if len(set(v)) != len(v):
            raise ValueError("outputs are listed twice")
        return v

    @model_validator(mode="after")
    def _consistent(self):
        if self.mode == "predict" and (self.base.task is None and self.base.problem is None):
            raise ValueError("mode predict needs base: {task: ...} or {problem: FILE}")
        if self.mode != "predict" and (self.base.task is not None or self.base.problem is not None):
            raise ValueError(f"mode {self.mode} needs base: {{case: ...}} or {{scenario: FILE}}")
        if self.sampling in ("random", "lhs"):
            if self.count is None:
                raise ValueError(f"{self.sampling} sampling needs count: N")
            missing = [k for k, p in self.parameters.items() if p.range is None]
            if missing:
                raise ValueError(f"{self.sampling} sampling needs a range for {', '.join(missing)}")
        if self.sampling == "table":
            lengths = {k: len(p.values or ()) for k, p in self.parameters.items()}
            if any(p.values is None for p in self.parameters.values()) or len(set(lengths.values())) != 1:
                raise ValueError(f"table sampling needs values of equal length for every parameter, got {lengths}")
        allowed = {"simulate": {"t_end", "dt", "method"}, "cosimulate": {"t_end", "dt", "method", "scheme"},
                   "predict": {"intervals"}}[self.mode]
        unknown = sorted(set(self.options) - allowed)
        if unknown:
            raise ValueError(f"options {unknown} do not apply to mode {self.mode} (allowed: {sorted(allowed)})")
        return self


def load_sweep(path: str | Path) -> tuple[SweepSpec, Path]:
    """The spec in ``path`` and the folder its relative file names are read from."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such sweep spec: {path}")
    if path.stat().st_size > MAX_SPEC_BYTES:
        raise InputError(f"{path}: {path.stat().st_size} bytes; a sweep spec is at most {MAX_SPEC_BYTES} bytes")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError, RecursionError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}" if mark is not None else ""
        raise InputError(f"{path}{where}: not a readable YAML file ({type(exc).__name__})") from None
    return spec_from_dict(doc, source=str(path)), path.parent


def spec_from_dict(doc, *, source: str = "sweep spec") -> SweepSpec:
    if not isinstance(doc, dict):
        raise InputError(f"{source}: a sweep spec is a mapping (name, base, mode, parameters, outputs, ...)")
    try:
        return SweepSpec.model_validate(doc)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "(top level)"
        raise InputError(f"{source}: {where}: {first['msg']}"
                         + (f" (and {exc.error_count() - 1} more problems)" if exc.error_count() > 1 else "")) \
            from None
