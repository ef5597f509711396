"""Shared CLI plumbing: resolving a case or scenario, and turning user errors into messages."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console
from rich.markup import escape

from equipoise.errors import InputError, PeerUnavailableError, RunError

if TYPE_CHECKING:  # the CLI starts without NumPy and CasADi; commands import what they run
    import numpy as np

    from equipoise.system.assembly import System

_err = Console(stderr=True)


class UserError(InputError):
    """A mistake in the user's command line: reported as one message, no traceback."""


@dataclass(frozen=True, eq=False)
class Target:
    """What a command runs: a system, its initial state and default horizon."""

    label: str
    system: System
    x0: np.ndarray
    t_end: float
    dt: float | None
    case: str | None  # built-in case name, or None for a scenario file
    variant: str | None
    source: Path | None = None  # the scenario file, or None for a built-in case
    tau: object = None  # the case's own input (a built-in case's controller), used when the command gives none
    key_numbers: object = None  # the case's own summary of a run (Case.key_numbers), or None

    def record(self) -> dict:
        """What rebuilds this target later (``summary.json``'s ``target``; see :func:`resolve_record`)."""
        if self.source is None:
            return {"label": self.label, "case": self.case, "variant": self.variant}
        path = self.source.resolve()
        return {"label": self.label, "case": None, "variant": None, "scenario": str(path),
                "scenario_sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def resolve(target: str, variant: str | None) -> Target:
    """A built-in case name or a scenario YAML path → :class:`Target`."""
    from equipoise.cases import CASES, get_case

    if target in CASES:
        try:
            c = get_case(target, variant)
        except KeyError as exc:
            raise UserError(str(exc.args[0])) from None
        v = variant or c.default_variant
        return Target(f"{target} ({v})", c.system, c.x0, c.t_end, None, target, v, tau=c.tau,
                      key_numbers=c.key_numbers)
    path = Path(target)
    if path.suffix.lower() in (".yaml", ".yml") or path.exists():
        if not path.exists():
            raise UserError(f"no such scenario file: {path}")
        if variant is not None:
            raise UserError("--case applies to built-in cases only; a scenario file sets its own initial state")
        from equipoise.scenario.loader import load_scenario

        sc = load_scenario(path)
        return Target(sc.name, sc.system, sc.x0, sc.t_end, sc.dt, None, None, path)
    raise UserError(f"unknown case '{target}' (built-in cases: {', '.join(CASES)}) and no such file")


def resolve_record(record: dict) -> Target:
    """The :class:`Target` that a :meth:`Target.record` describes.

    A scenario file must still be where it was and hold the same bytes (same
    SHA-256), or the model rebuilt would not be the one that ran.
    """
    if record.get("case"):
        return resolve(record["case"], record.get("variant"))
    if record.get("human_task"):
        return human_task_target(record)
    scenario = record.get("scenario")
    if not scenario:
        raise UserError("the run does not say what it ran (no target case or scenario in summary.json)")
    path = Path(scenario)
    if not path.exists():
        raise UserError(f"the run's scenario file {path} no longer exists")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if record.get("scenario_sha256") not in (None, digest):
        raise UserError(f"the scenario file {path} has changed since the run; run it again")
    return resolve(str(path), None)


def preflight(target: Target | None = None, out: Path | None = None, *, system: System | None = None) -> None:
    """Every check the writers of a run would make, made before the run starts.

    ``out`` must be a result folder of its own
    (:func:`~equipoise.results.runfolder.check_out_path`); the names of the
    target's model, coordinates and items must be ones every result file can
    hold, and make no result column twice (:func:`~equipoise.results.names.name_problems`).
    """
    from equipoise.results.names import name_problems
    from equipoise.results.runfolder import check_out_path

    if out is not None:
        check_out_path(out)
    system = system if system is not None else target.system if target is not None else None
    if system is not None:
        problems = name_problems(model=system.model.name, coordinates=list(system.coordinate_names),
                                 items=[e.name for e in system.equipment],
                                 torques=list(system.coordinate_names[:system.primary.nq]))
        if problems:
            where = target.source or target.label if target is not None else system.model.name
            raise UserError(f"{where}: " + "; ".join(problems))


def run_guarded(fn) -> None:
    """Run ``fn``; user-facing errors become one red message and exit status 2."""
    try:
        fn()
    # OSError: a path that cannot be read or made; PeerUnavailableError: an optional package to install
    except (UserError, InputError, ValueError, OSError, PeerUnavailableError) as exc:
        _err.print(f"[red]error:[/red] {escape(str(exc))}", soft_wrap=True)
        raise typer.Exit(2) from None
    except RunError as exc:  # a valid run failed: nothing written
        _err.print(f"[red]run failed:[/red] {escape(str(exc))}", soft_wrap=True)
        raise typer.Exit(1) from None
    except MemoryError:  # an estimate (integrate.budget) missed: still one line, and nothing written
        _err.print("[red]run failed:[/red] out of memory; make the run smaller (a larger step, fewer nodes)")
        raise typer.Exit(1) from None
    except RecursionError:
        _err.print("[red]run failed:[/red] an input is nested too deeply to process")
        raise typer.Exit(1) from None


HUMAN_TASKS = ("human-lift", "human-helmet", "human-step")
EQUIPMENT = {"human-lift": ("none", "backpack"), "human-helmet": ("none", "helmet", "helmet-device"),
             "human-step": ("none", "backpack")}


def human_task_equipment(task: str, arg: str):
    """A human task's equipment: one of its named choices, or the items of a scenario YAML."""
    if arg in EQUIPMENT[task]:
        return arg
    path = Path(arg)
    if path.suffix.lower() not in (".yaml", ".yml") or not path.exists():
        raise UserError(f"--equipment: '{arg}' is not {', '.join(EQUIPMENT[task])} or an existing scenario YAML")
    from equipoise.scenario.loader import load_scenario

    return list(load_scenario(path).system.equipment)


def human_task_target(record: dict):
    """The :class:`~equipoise.cli.common.Target` of a human task's run folder record (for ``animate``)."""
    from equipoise.prediction import human_tasks as H

    task = record["human_task"]
    if task not in HUMAN_TASKS:
        raise UserError(f"the run names an unknown human task '{task}'")
    kw = {k: record[k] for k in ("mass", "height", "body") if record.get(k) is not None}
    if task == "human-step":
        from equipoise.prediction.walk_task import step_system as build
    else:
        build = H.helmet_system if task == "human-helmet" else H.lift_system
    system = build(equipment=human_task_equipment(task, str(record.get("equipment") or EQUIPMENT[task][0])), **kw)
    return Target(record.get("label", task), system, system.initial_state(), 0.0, None, None, None)
