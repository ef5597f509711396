"""``equipoise bench``: run the performance benchmarks and print their tables."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from equipoise.bench import BENCHMARKS, check_peers, run_benchmark
from equipoise.results.jsonable import write_json
from equipoise.cli.common import UserError


def run_bench(names: list[str], *, quick: bool, out: Path | None, console: Console) -> None:
    names = names or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise UserError(f"unknown benchmark(s) {', '.join(unknown)}; available: {', '.join(BENCHMARKS)}")
    check_peers(names)  # before any benchmark runs: one line naming the extra, not a traceback midway
    tables = {}
    for n in names:
        t = run_benchmark(n, quick=quick)
        t.render(console)
        tables[n] = t.as_dict()
    if out is not None:
        write_json(out / "benchmarks.json", tables)
        console.print(f"wrote {out / 'benchmarks.json'}")
