"""Tables of rows as CSV: one writer (atomic, floats in ``repr`` so they read back exactly) and one reader.

Used for every tabular output of the studies (``errors.csv``, ``orders.csv``,
``failures.csv``, ``stability.csv``, ``sweep.csv``).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from equipoise.results.atomic import atomic_write_text


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_rows_csv(rows: Iterable[Mapping], path: str | Path, columns: Sequence[str]) -> Path:
    """Write ``rows`` (mappings with every one of ``columns``) as CSV, atomically; ``None`` is an empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for i, r in enumerate(rows):
        missing = [c for c in columns if c not in r]
        if missing:
            raise ValueError(f"row {i} of {Path(path).name} lacks {missing}")
        w.writerow([_cell(r[c]) for c in columns])
    return atomic_write_text(path, buf.getvalue())


def read_rows_csv(path: str | Path) -> list[dict]:
    """Rows of a CSV table; fields that parse as numbers become floats, empty cells ``None``."""
    def value(s: str):
        if s == "":
            return None
        try:
            return float(s)
        except ValueError:
            return s

    with open(path, newline="") as fh:
        return [{k: value(v) for k, v in r.items()} for r in csv.DictReader(fh)]
