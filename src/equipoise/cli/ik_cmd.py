"""``equipoise ik``: marker-based inverse kinematics of a model from a ``.c3d`` or ``.trc`` file."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console

from equipoise.cli.common import UserError, run_guarded


def _pairs(items: List[str], flag: str) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise UserError(f"{flag} takes MARKER=VALUE, got '{item}'")
        out[key] = value
    return out


def _ik(markers: Path, model: str, out: Path, site: List[str], weight: List[str], tol: float,
        console: Console) -> None:
    from equipoise.cli.human_cmd import _load
    from equipoise.errors import RunError
    from equipoise.prediction.ik import inverse_kinematics
    from equipoise.report.ik_run import write_ik_run
    from equipoise.results.markers import read_markers
    from equipoise.results.runfolder import check_out_path
    from equipoise.system.assembly import System

    check_out_path(out)
    weights = {}
    for m, w in _pairs(weight, "--weight").items():
        try:
            weights[m] = float(w)
        except ValueError:
            raise UserError(f"--weight {m}={w}: not a number") from None
    obj, _ = _load(model, None, [])
    # a case or scenario: the body's coordinates (markers are on the body; the equipment's are not measured)
    body = obj.primary if isinstance(obj, System) else obj
    data = read_markers(markers)
    result = inverse_kinematics(body, data, sites=_pairs(site, "--site") or None, weights=weights, tol=tol)
    files = write_ik_run(result, out, extra={"target": {"model": model, "markers": str(markers.resolve())}})
    worst = max(result.rms, key=lambda m: result.rms[m])
    console.print(f"{body.name}: {result.time.size} frames, {len(result.markers)} markers on sites; residual RMS "
                  f"largest for {worst}: {result.rms[worst] * 1e3:.3g} mm; wrote {out}/", soft_wrap=True)
    if result.undetermined:
        console.print("no marker moves with " + ", ".join(result.undetermined) + " (kept at 0)")
    console.print(f"report: {files['report']}")
    if not result.ok:
        raise RunError(f"{int((~result.converged).sum())} of {result.time.size} frames did not converge "
                       f"(largest Gauss-Newton step {result.step.max():.3g}); the folder {out} records them")


def register(app: typer.Typer, console: Console) -> None:
    """Add ``ik`` to the root app."""

    @app.command("ik")
    def ik_cmd(
        markers: Path = typer.Argument(..., metavar="MARKERS", help="a .c3d or .trc marker file"),
        model: str = typer.Option(..., "--model", help="a built-in human (`equipoise humans`) or case, a scenario "
                                  "YAML, or a URDF/MJCF/.osim file; its sites are the markers"),
        out: Path = typer.Option(Path("out/ik"), "--out", help="output folder"),
        site: List[str] = typer.Option([], "--site", help="MARKER=SITE: the site a marker sits on (default: the "
                                       "site of the same name); repeatable"),
        weight: List[str] = typer.Option([], "--weight", help="MARKER=W: a marker's weight (default 1); repeatable"),
        tol: float = typer.Option(1e-10, "--tol", help="a frame converges when its Gauss-Newton step is at most this "
                                  "(rad or m)"),
    ) -> None:
        """Joint angles per frame from markers (weighted least squares), with each marker's residual."""
        run_guarded(lambda: _ik(markers, model, out, site, weight, tol, console))
