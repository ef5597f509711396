"""The ``equipoise`` command line (typer + rich).

User errors (a bad file, an unknown case, an invalid option) print a clear
message and exit with status 2, without a traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from .common import UserError, resolve, run_guarded

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="equipoise: bodies carrying equipment — monolithic reference, co-simulation, prediction.")
console = Console()


@app.command("cases")
def cases_cmd() -> None:
    """List the built-in cases."""
    from ..cases import CASES, INITIAL_ANGLES

    table = Table(title="built-in cases")
    table.add_column("case")
    table.add_column("description")
    for name, desc in CASES.items():
        table.add_row(name, desc)
    console.print(table)
    console.print("initial positions (--case): " + ", ".join(f"{k} (θ1 = {v:+.4f} rad)" for k, v in INITIAL_ANGLES.items()))


@app.command("simulate")
def simulate_cmd(
    target: str = typer.Argument(..., metavar="CASE_OR_YAML", help="a built-in case name or a scenario YAML file"),
    case: Optional[str] = typer.Option(None, "--case", help="initial position: vertical, intermediate or horizontal"),
    t_end: Optional[float] = typer.Option(None, "--t-end", help="horizon [s] (default: the case's, 3 s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="output interval (reference) or step (fixed-step) [s]; default 0.001"),
    method: str = typer.Option("reference", "--method", help="reference (adaptive CVODES), rk4, rk3, heun or euler"),
    out: Path = typer.Option(Path("out/simulate"), "--out", help="output folder"),
) -> None:
    """Simulate a case or scenario; write trajectory.csv, summary.json and plots to --out."""
    from .simulate_cmd import run_simulate

    run_guarded(lambda: run_simulate(resolve(target, case), t_end=t_end, dt=dt, method=method, out=out,
                                     console=console))


@app.command("demo")
def demo_cmd(out: Path = typer.Option(Path("out/demo"), "--out", help="output folder")) -> None:
    """The two-link + spring-mass-damper case from all three initial positions (monolithic reference, 3 s)."""
    from .simulate_cmd import run_demo

    run_guarded(lambda: run_demo(out=out, console=console))


from .study_cmd import study_app  # noqa: E402  (light: heavy imports happen inside the commands)

app.add_typer(study_app, name="study")


def main() -> None:  # console-script entry point
    try:
        app()
    except UserError as exc:  # pragma: no cover - typer normally handles via run_guarded
        console.print(f"[red]error:[/red] {exc}")
        sys.exit(2)
