"""``equipoise humans`` and ``equipoise inspect``: the built-in bodies, and any model's tree, masses and sites."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from equipoise.cli.common import UserError, run_guarded

MODEL_FILES = (".urdf", ".xml", ".mjcf", ".osim")


def _humans(console: Console) -> None:
    from equipoise.model.human import BUILTIN_HUMANS, builtin_human

    table = Table(title="built-in human bodies (de Leva 1996; docs/humans.md)")
    for col in ("name", "height m", "mass kg", "coordinates", "sites"):
        table.add_column(col)
    for name, kw in BUILTIN_HUMANS.items():
        m = builtin_human(name)
        table.add_row(name, f"{kw['height']:g}", f"{kw['mass']:g}", str(m.nv), ", ".join(s.name for s in m.sites))
    console.print(table)
    console.print("any size: equipoise.model.human.human(height=, mass=, sex=, plane='sagittal'|'3d', "
                  "base='feet'|'pelvis'|'floating')")


def _load(target: str, base: Optional[str], drop: List[str], clip_inertias: bool = False):
    """``(model or system, notes)`` for a built-in human or case, a scenario YAML, or a URDF/MJCF/.osim file."""
    from equipoise.cases import CASES
    from equipoise.model.human import BUILTIN_HUMANS, builtin_human

    path = Path(target)
    if path.suffix.lower() in MODEL_FILES:
        from equipoise.errors import InvalidModelError, ModelImportError, PeerUnavailableError
        from equipoise.scenario.importer import density_notes, load_model

        try:
            if path.suffix.lower() == ".osim":
                return load_model(path, base=base, drop=drop, clip_inertias=clip_inertias), []
            if clip_inertias:
                raise UserError("--clip-inertias applies to .osim files only")
            return load_model(path, base=base, drop=drop), density_notes(path)
        except PeerUnavailableError as exc:
            raise UserError(str(exc)) from None
        except ModelImportError as exc:
            import re

            named = re.search(r"drop=\(['\"]([\w-]+)['\"]", str(exc))
            hint = f" (on the command line: --drop {named.group(1)})" if named else ""
            raise UserError(f"{exc}{hint}") from None
        except InvalidModelError as exc:
            hint = " (on the command line: --clip-inertias)" if "clip_inertias=True" in str(exc) else ""
            raise UserError(f"{exc}{hint}") from None
    if base is not None or drop or clip_inertias:
        raise UserError("--base, --drop and --clip-inertias apply to model files (URDF, MJCF, .osim) only")
    if target in BUILTIN_HUMANS:
        return builtin_human(target), []
    if target in CASES or path.suffix.lower() in (".yaml", ".yml") or path.exists():
        from equipoise.cli.common import resolve

        return resolve(target, None).system, []
    raise UserError(f"unknown model '{target}': not a built-in human ({', '.join(BUILTIN_HUMANS)}), "
                    f"a built-in case ({', '.join(CASES)}), a scenario YAML or a URDF/MJCF/.osim file")


def _inspect(target: str, base: Optional[str], drop: List[str], console: Console, out: Optional[Path] = None,
             clip_inertias: bool = False) -> None:
    import numpy as np

    from equipoise.system.assembly import System
    from equipoise.system.mass_report import mass_report

    obj, notes = _load(target, base, drop, clip_inertias)
    model = obj.model if isinstance(obj, System) else obj
    tree = Table(title=f"{model.name}: {model.nbodies} bodies, {model.nv} coordinates")
    for col in ("body", "parent", "joint", "kind", "axis", "mass kg"):
        tree.add_column(col)
    for b, j in zip(model.bodies, model.joints):
        axis = "" if j.kind == "fixed" else np.array2string(j.axis, precision=3)
        tree.add_row(b.name, j.parent or "(base)", j.name, j.kind, axis, f"{b.inertial.mass:.4f}")
    console.print(tree)
    sites = Table(title=f"{len(model.sites)} sites")
    for col in ("site", "body", "position in body (m)"):
        sites.add_column(col)
    for s in model.sites:
        sites.add_row(s.name, s.body, np.array2string(s.p_BS, precision=4))
    console.print(sites)
    report = mass_report(obj, notes=notes)
    for line in report.lines():
        console.print(line, markup=False, highlight=False, soft_wrap=True)
    console.print(f"mass report: {report.status}")
    if out is not None:
        console.print(f"3D view: {_write_pose_view(obj, out)}")


def _write_pose_view(obj, out: Path) -> Path:
    """``out/view3d.html``: the model (and its equipment) at its reference pose, every coordinate zero."""
    import numpy as np

    from equipoise.report.view3d import VIEW3D, write_view3d
    from equipoise.results.trajectory import Trajectory
    from equipoise.system.assembly import System, assemble

    system = obj if isinstance(obj, System) else assemble(obj, [])
    pose = Trajectory(np.zeros(1), {c: np.zeros(1) for c in system.coordinate_names},
                      meta={"model": f"{system.model.name} at its reference pose"})
    out.mkdir(parents=True, exist_ok=True)
    return write_view3d(system, pose, out / VIEW3D)


def register(app: typer.Typer, console: Console) -> None:
    """Add ``humans`` and ``inspect`` to the root app."""

    @app.command("humans")
    def humans_cmd() -> None:
        """List the built-in human bodies and their sites."""
        run_guarded(lambda: _humans(console))

    @app.command("inspect")
    def inspect_cmd(
        target: str = typer.Argument(..., metavar="MODEL",
                                     help="a built-in human or case, a scenario YAML, or a URDF/MJCF/.osim file"),
        base: Optional[str] = typer.Option(None, "--base", help="URDF/MJCF: 'floating', or a root body to weld "
                                           "(default: the file's own base)"),
        drop: List[str] = typer.Option([], "--drop", help="URDF/MJCF: discard a feature the tree cannot hold "
                                       "(equalities, armature, frictionloss, gravcomp, fluid, tendons); .osim: "
                                       "muscles, forces, constraints, locks, or splines (frozen at the default "
                                       "pose); repeatable"),
        clip_inertias: bool = typer.Option(False, "--clip-inertias", help=".osim: lower a principal moment that "
                                           "breaks the triangle inequality to the sum of the other two"),
        out: Optional[Path] = typer.Option(None, "--out", help="also write DIR/view3d.html, an interactive 3D view "
                                           "of the model at its reference pose"),
    ) -> None:
        """Print a model's tree, masses and sites, and its mass and sanity report."""
        run_guarded(lambda: _inspect(target, base, drop, console, out, clip_inertias))
