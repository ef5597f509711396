"""The report of a study or prediction folder: everything the command wrote, on one page.

``study`` and ``predict`` write CSV tables, a ``summary.json`` and figures
into one folder; :func:`write_folder_report` turns that folder into
``DIR/report.html`` with :func:`~equipoise.report.html.write_report`:

1. what was run: the summary's options, flattened;
2. the key numbers: every CSV table in the folder (``errors.csv``,
   ``orders.csv``, ``stability.csv``, ...; long tables are cut at
   ``max_rows`` with a note) and the summary's scalar results;
3. every figure (PNG/GIF) and animation in the folder;
4. links to the data files.

It reads only what is on disk, so the page shows exactly what was written.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from equipoise.report.html import Image, KeyValues, Links, Section, Table, Text, write_report

FIGURE_SUFFIXES = (".png", ".gif", ".mp4")
DATA_SUFFIXES = (".csv", ".json", ".h5", ".sto", ".mot")
# summary.json keys that say what was run (the rest are results)
RUN_KEYS = ("command", "target", "case", "cases", "task", "options", "problem", "solver", "solvers", "schemes",
            "scheme", "dts", "dt", "t_end", "transcription", "coupling", "objective_kind", "variants", "masses",
            "stiffnesses", "mass_ratios")


def _scalars(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_scalars(v, key + "."))
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[key] = v
        elif isinstance(v, list) and len(v) <= 8 and all(isinstance(x, (int, float, str)) for x in v):
            out[key] = v
    return out


def _number(cell: str):
    try:
        return float(cell)
    except ValueError:
        return cell


def _csv_table(path: Path, max_rows: int) -> list:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return []
    head, body = rows[0], [[_number(c) for c in r] for r in rows[1:]]
    blocks = [Table(head, body[:max_rows], caption=f"{path.name} (4 significant digits here; full precision in the file)")]
    if len(body) > max_rows:
        blocks.append(Text(f"{path.name}: first {max_rows} of {len(body)} rows shown; the file has them all."))
    return blocks


def write_folder_report(out_dir: str | Path, title: str, *, options: dict | None = None,
                        max_rows: int = 60) -> Path:
    """Write ``out_dir/report.html`` from the files in ``out_dir``; return its path."""
    out = Path(out_dir)
    summary = {}
    if (out / "summary.json").is_file():
        summary = json.loads((out / "summary.json").read_text())
    run = dict(options or {})
    for key in RUN_KEYS:
        v = summary.get(key)
        if isinstance(v, dict):
            run.update({f"{key}.{k}": x for k, x in _scalars(v).items()})
        elif v is not None and key in _scalars({key: v}):
            run[key] = v
    sections = [Section("What was run", [KeyValues(run or {"folder": str(out)}, caption="command and options")])]
    tables: list = []
    for p in sorted(out.glob("*.csv")):
        tables += _csv_table(p, max_rows)
    results = _scalars({k: v for k, v in summary.items() if k not in RUN_KEYS})
    if results:
        tables.append(KeyValues(dict(list(results.items())[:80]), caption="summary.json"))
    sections.append(Section("Key numbers", tables or [Text("no tables were written")]))
    figs = [Image(p, caption=p.name) for p in sorted(out.iterdir()) if p.suffix in FIGURE_SUFFIXES]
    sections.append(Section("Figures", figs or [Text("no figures were written (--no-plots?)")]))
    data = {p.name: p.name for p in sorted(out.iterdir()) if p.suffix in DATA_SUFFIXES}
    if data:
        sections.append(Section("Files", [Links(data, caption="data files in this folder")]))
    status = summary.get("status", "")
    return write_report(out, title, sections, subtitle=f"status: {status}" if status else "")
