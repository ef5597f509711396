"""``equipoise export-fmu``: an item of equipment of a case or scenario as an FMI 3 (or 2) co-simulation FMU."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

from equipoise.cli.common import UserError, resolve, run_guarded


def _export(target: str, item: Optional[str], out: Path, method: str, substeps: int, fmi_version: int,
            console: Console) -> None:
    import time

    from equipoise.fmi.export import export_fmu

    if out.suffix != ".fmu":
        raise UserError(f"--out {out}: an FMU file name ends in .fmu")
    tg = resolve(target, None)
    names = [e.name for e in tg.system.equipment]
    if not names:
        raise UserError(f"{tg.label} has no equipment to export")
    if item is None:
        if len(names) > 1:
            raise UserError(f"{tg.label} has {len(names)} items ({', '.join(names)}): name one with --item")
        item = names[0]
    elif item not in names:
        raise UserError(f"--item {item}: no such item in {tg.label} (its items: {', '.join(names)})")
    wall = time.perf_counter()
    # the item starts where the case or scenario starts it (the FMU's q0.*/v0.* parameters can change that)
    path = export_fmu(tg.system, item, out, method=method, substeps=substeps, fmi_version=fmi_version, x0=tg.x0)
    wall = time.perf_counter() - wall
    console.print(f"wrote {path} (FMI {fmi_version} co-simulation, '{item}' of {tg.label}, {method} with {substeps} sub-step"
                  f"{'s' if substeps != 1 else ''} per communication step; built in {wall:.1f} s)")


def register(app: typer.Typer, console: Console) -> None:
    @app.command("export-fmu")
    def export_fmu_cmd(
        target: str = typer.Argument(..., metavar="CASE_OR_YAML", help="a built-in case name or a scenario YAML file"),
        item: Optional[str] = typer.Option(None, "--item", help="the item of equipment to export (default: the only one)"),
        out: Path = typer.Option(..., "--out", help="the FMU file to write (.fmu)"),
        method: str = typer.Option("rk4", "--method", help="the FMU's own fixed-step method: rk4, rk3, heun or euler"),
        substeps: int = typer.Option(1, "--substeps", min=1, help="the FMU's steps per communication step"),
        fmi_version: int = typer.Option(3, "--fmi-version", min=2, max=3, help="FMI 3 (default) or 2"),
    ) -> None:
        """Export an item of equipment as an FMI 3 (or 2) co-simulation FMU (CasADi-generated C of its dynamics and wrench,
        its own fixed-step integrator, state get/set, directional derivatives); needs FMPy and a C compiler."""
        run_guarded(lambda: _export(target, item, out, method, substeps, fmi_version, console))
