"""Benchmark plumbing: medians over repeats, and a table with ratios to a peer run in the same process."""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field

from rich.console import Console
from rich.markup import escape
from rich.table import Table


def median_time(fn, *, repeats: int = 7, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` in seconds over ``repeats`` runs, after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def median_times(*fns, repeats: int = 7, warmup: int = 1, clock=time.perf_counter) -> list[float]:
    """Median time of each of ``fns`` in seconds, interleaved: each round runs every function once.

    Peers timed this way see the same machine load, so their ratio holds
    even when the load changes during the run.  ``clock=time.process_time``
    (CPU time of this process) suits single-threaded work on a shared
    machine: time the scheduler gives to other processes is not counted.
    """
    for _ in range(warmup):
        for fn in fns:
            fn()
    ts: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, out in zip(fns, ts):
            t = clock()
            fn()
            out.append(clock() - t)
    return [statistics.median(t) for t in ts]


@dataclass
class BenchTable:
    """Rows of a benchmark report; ``target`` is the stated goal, ``met`` is decided by the caller."""

    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, *row) -> None:
        self.rows.append(list(row))

    def render(self, console: Console | None = None) -> None:
        console = console or Console()
        if console.width < 150 and not console.is_terminal:  # files and pipes: no folding of wide tables
            console = Console(width=150, file=console.file)
        t = Table(title=escape(self.title))
        for c in self.columns:  # plain text: "[s]" in a header is not markup
            t.add_column(escape(c), justify="right")
        for r in self.rows:
            t.add_row(*[escape(_fmt(x)) for x in r])
        console.print(t)
        for n in self.notes:
            console.print(f"  {escape(n)}")

    def as_dict(self) -> dict:
        """JSON-ready (strict JSON, as ``bench --out`` writes it): a non-finite number (no value) is ``None``."""
        rows = [[None if isinstance(x, float) and not math.isfinite(x) else x for x in r] for r in self.rows]
        return {"title": self.title, "columns": self.columns, "rows": rows, "notes": self.notes}


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)
