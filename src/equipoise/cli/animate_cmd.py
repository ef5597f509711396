"""``equipoise animate DIR``: an animation from any saved run folder.

The model is rebuilt from ``summary.json``'s ``target`` (a built-in case and
its initial position, a scenario file, or a prediction problem file, a file
checked by its SHA-256; see :mod:`equipoise.report.rundir`), the coordinates
come from the run's ``trajectory.h5`` (or ``trajectory.csv``).  Simulate,
co-simulation and predict folders all qualify.  The folder must be complete
(its ``manifest.json`` matches its files); an animation written into it is
added to the manifest.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from rich.console import Console

from equipoise.report.animation import animate
from equipoise.report.rundir import load_run, read_summary
from equipoise.results.runfolder import amend_run_folder
from equipoise.cli.common import UserError, resolve_record

FORMATS = ("gif", "mp4")


def run_animate(run_dir: Path, *, out: Path | None, reference: Path | None, fps: int, speed: float,
                fmt: str, console: Console) -> Path:
    if fmt not in FORMATS:
        raise UserError(f"unknown --format '{fmt}'; choose gif or mp4")
    traj = load_run(run_dir)
    system, label = run_system(run_dir, traj)
    ref = load_run(reference) if reference is not None else None
    path = out if out is not None else run_dir / f"animation.{fmt}"
    inside = path.resolve().parent == run_dir.resolve()
    with amend_run_folder(run_dir) if inside else contextlib.nullcontext():  # the manifest lists it
        try:
            animate(system, traj, path, reference=ref, fps=fps, speed=speed, title=label)
        except RuntimeError as exc:  # no ffmpeg for MP4
            raise UserError(str(exc)) from None
    console.print(f"[green]{label}[/green]: wrote {path}")
    return path


def run_system(run_dir: Path, traj):
    """``(system, label)``: the model that made the run folder ``run_dir`` (whose trajectory is ``traj``), rebuilt
    from its ``summary.json`` ``target`` and checked against the run's coordinates."""
    summary = read_summary(run_dir)
    if not summary.get("target"):
        raise UserError(f"{run_dir}/summary.json does not say what was run (no 'target'): cannot rebuild the model")
    record = summary["target"]
    if record.get("prediction") and not record.get("case"):
        system = _problem_system(record)
    else:
        system = resolve_record(record).system
    recorded = traj.meta.get("coordinates")
    if recorded is not None and list(recorded) != list(system.coordinate_names):
        raise UserError(f"{run_dir}: the rebuilt model's coordinates {list(system.coordinate_names)} are not the "
                        f"run's {recorded}")
    return system, record.get("label") or run_dir.name


def _problem_system(record: dict):
    """The system of a prediction problem file (which must hold the bytes it held at run time)."""
    import hashlib

    from equipoise.prediction.spec import load_prediction

    path = Path(record["prediction"])
    if not path.exists():
        raise UserError(f"the run's prediction problem file {path} no longer exists")
    if record.get("prediction_sha256") not in (None, hashlib.sha256(path.read_bytes()).hexdigest()):
        raise UserError(f"the prediction problem file {path} has changed since the run; run it again")
    return load_prediction(path).problem.system
