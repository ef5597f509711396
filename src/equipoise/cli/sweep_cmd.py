"""``equipoise sweep SPEC.yaml --out DIR``: thousands of variants on local processes or a Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console


def run_sweep_command(spec_path: Path, *, out: Path, workers: Optional[int], dask_local: Optional[int],
                      scheduler: Optional[str], report: bool, console: Console) -> None:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TaskProgressColumn, TextColumn, \
        TimeElapsedColumn, TimeRemainingColumn

    from equipoise.cli.common import UserError
    from equipoise.sweeps import DaskExecutor, LocalProcesses, load_sweep, run_sweep
    from equipoise.sweeps.runner import plan_sweep

    if sum(x is not None for x in (workers, dask_local, scheduler)) > 1:
        raise UserError("give at most one of --workers, --dask-local and --scheduler")
    if str(out) in ("", "."):
        raise UserError("--out must name a folder of its own for the sweep")
    spec, root = load_sweep(spec_path)
    plan = plan_sweep(spec, root=root)  # every name and value checked before a worker starts
    if dask_local is not None:
        executor = DaskExecutor(local_workers=dask_local)
    elif scheduler is not None:
        executor = DaskExecutor(scheduler=scheduler)
    else:
        executor = LocalProcesses(workers)
    err = Console(stderr=True)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TaskProgressColumn(),
               TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    try:
        with Progress(*columns, console=err, transient=False) as prog:
            task = prog.add_task(f"{spec.name} ({spec.mode}, {executor.description})", total=None, rate="")
            started: dict = {}

            def progress(done: int, total: int) -> None:
                import time

                if "t" not in started:
                    started.update(t=time.perf_counter(), done=done)
                dt = time.perf_counter() - started["t"]
                rate = (done - started["done"]) / dt * 60 if dt > 0 else 0.0
                prog.update(task, completed=done, total=total, rate=f"{rate:,.0f} variants/min" if rate else "")

            res = run_sweep(spec, out=out, root=root, executor=executor, progress=progress, report=report,
                            plan=plan)
    finally:
        executor.shutdown()
    c = res.counts
    console.print(f"[green]{spec.name}[/green]: {c['variants']} variants, {c['done']} done, {c['failed']} failed, "
                  f"{c['skipped']} skipped (done before); {res.wall_time_s:.1f} s on {res.executor}")
    console.print(f"wrote {out}/summary.parquet, summary.csv, summary.json, runs/"
                  + (", report.html" if report else ""), soft_wrap=True, highlight=False)
    if res.errors:
        kinds = sorted({e["error_type"] for e in res.errors})
        console.print(f"[yellow]{len(res.errors)} variants failed[/yellow] ({', '.join(kinds)}); "
                      "each is listed in summary.json", highlight=False)


def register(app, console: Console) -> None:
    """Add ``sweep`` to the typer ``app`` (imports stay lazy)."""
    from equipoise.cli.common import run_guarded

    @app.command("sweep")
    def sweep_cmd(
        spec: Path = typer.Argument(..., metavar="SPEC.yaml", help="the sweep spec (docs/sweeps.md)"),
        out: Path = typer.Option(Path("out/sweep"), "--out", help="output folder (resumable: rerun to finish)"),
        workers: Optional[int] = typer.Option(None, "--workers", min=1,
                                              help="local worker processes (default: every core)"),
        dask_local: Optional[int] = typer.Option(None, "--dask-local", min=1, metavar="N",
                                                 help="run on a Dask LocalCluster of N worker processes"),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="tcp://HOST:PORT",
                                                help="run on the running Dask cluster at this address"),
        report: bool = typer.Option(True, "--report/--no-report", help="write report.html"),
    ) -> None:
        """Run every variant of a sweep spec (simulate, cosimulate or predict); one file per variant, written
        atomically; summary.parquet/.csv/.json and report.html. Rerunning the same spec skips what is done."""
        run_guarded(lambda: run_sweep_command(spec, out=out, workers=workers, dask_local=dask_local,
                                              scheduler=scheduler, report=report, console=console))
