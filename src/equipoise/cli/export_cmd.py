"""``equipoise export-osim``: a model, or a body with its equipment, as an OpenSim ``.osim`` file."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

from equipoise.cli.common import run_guarded


def _export(target: str, case: Optional[str], out: Path, console: Console) -> None:
    from equipoise.cases import CASES
    from equipoise.cli.common import UserError, resolve
    from equipoise.cli.human_cmd import _load
    from equipoise.export.osim import osim_coordinates, write_osim

    x0 = None
    if target in CASES or Path(target).suffix.lower() in (".yaml", ".yml"):
        found = resolve(target, case)  # a case or scenario: its start state is the model's default state
        obj, x0 = found.system, found.x0
    elif case is not None:
        raise UserError("--case applies to a built-in case only")
    else:
        obj, _ = _load(target, None, [])
    model = getattr(obj, "model", obj)
    if out.is_dir():
        raise UserError(f"--out {out}: is a folder; give the .osim file's name")
    out.parent.mkdir(parents=True, exist_ok=True)
    write_osim(obj, out, x0=x0)
    paths = osim_coordinates(model)
    console.print(f"{model.name}: {model.nbodies} bodies, {model.nv} coordinates, {len(model.sites)} markers; "
                  f"wrote {out}", soft_wrap=True)
    console.print("coordinates: " + ", ".join(f"{c} → {p}" for c, p in paths.items()), soft_wrap=True)


def register(app: typer.Typer, console: Console) -> None:
    """Add ``export-osim`` to the root app."""

    @app.command("export-osim")
    def export_osim_cmd(
        target: str = typer.Argument(..., metavar="MODEL", help="a built-in case or human, a scenario YAML, or a "
                                     "URDF/MJCF/.osim file"),
        case: Optional[str] = typer.Option(None, "--case", help="a case's initial position (default: its own), "
                                           "written as the coordinates' default values and speeds"),
        out: Path = typer.Option(Path("out/model.osim"), "--out", help="the .osim file to write"),
    ) -> None:
        """Write the model with its equipment as an OpenSim 4 .osim: bodies, joints, coordinates, spring-dampers,
        sites as markers (docs/opensim.md)."""
        run_guarded(lambda: _export(target, case, out, console))
