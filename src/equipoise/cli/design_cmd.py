"""``equipoise design PROBLEM.yaml --out DIR``: sensitivities, co-design and a trade-off front of a prediction.

The file is a prediction problem file with a ``design`` section (:mod:`equipoise.design.spec`); the run
folder is :func:`equipoise.report.design.write_design`'s.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from equipoise.cli.common import run_guarded


def _design(problem: Path, out: Path, console: Console) -> None:
    from equipoise.design.spec import load_design
    from equipoise.design.study import run_design
    from equipoise.report.design import write_design

    spec = load_design(problem)
    with console.status("solving the design study ..."):
        study = run_design(spec)
    files = write_design(out, study)
    if study.sensitivity is not None:
        for r in study.sensitivity.rows():
            side = f" (one-sided: {r['one_sided']})" if r["one_sided"] else ""
            console.print(f"  dJ*/d{r['parameter']} = {r['dJ_dp']:+.6e} per {r['unit']}{side}")
    if study.codesign is not None:
        c = study.codesign
        console.print(f"  co-design: J* {c.nominal_objective:.6g} -> {c.objective:.6g} at "
                      + ", ".join(f"{k} = {v:.6g}" for k, v in c.theta.items()))
    if study.front is not None:
        console.print(f"  front: {len(study.front.points)} points of J* against {study.front.second}")
    console.print(f"{study.status}: wrote {out}/ ({', '.join(sorted(p.name for p in files.values()))})")


def register(app: typer.Typer, console: Console) -> None:
    """Add ``design`` to the root app."""

    @app.command("design")
    def design_cmd(
        problem: Path = typer.Argument(..., metavar="PROBLEM.yaml",
                                       help="a prediction problem file with a design section"),
        out: Path = typer.Option(Path("out/design"), "--out", help="output folder"),
    ) -> None:
        """Sensitivities of the optimal motion to equipment parameters, co-design of equipment and motion, and a
        trade-off front; write design.csv, sensitivities.csv, pareto.csv, trajectory.csv, tornado.png, front.png,
        report.html and summary.json to --out."""
        run_guarded(lambda: _design(problem, out, console))
