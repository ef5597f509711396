"""Results: a trajectory of named arrays with units, metadata and a status.

The CSV column contract (``trajectory.csv``):

* ``time`` (s);
* for every coordinate ``c`` in model order: ``c``, ``c_dot``, ``c_ddot``;
  primary joints keep their names, equipment coordinates are
  ``<equipment>.<coord>`` (the thesis's spring-mass-damper is ``smd.r``);
* for every item of equipment, the wrench on the body in world axes:
  ``<equipment>.Fx, .Fy, .Fz, .Mx, .My, .Mz`` (moment about the attachment
  point).

Other producers may add columns (``tau_<joint>`` in predictions).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .atomic import atomic_write_text

WRENCH_COMPONENTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
WRENCH_UNITS = ("N", "N", "N", "N·m", "N·m", "N·m")


@dataclass(eq=False)
class Trajectory:
    """Sampled results on a time grid.

    ``columns`` maps a name to a 1-D array of the same length as ``time``;
    ``units`` gives each column's unit; ``meta`` holds model, options,
    versions and solver statistics (JSON-serialisable); ``status`` is
    ``"success"`` unless the producer says otherwise.
    """

    time: np.ndarray
    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    status: str = "success"

    def __post_init__(self):
        self.time = np.asarray(self.time, float).reshape(-1)
        cols = {}
        for k, v in self.columns.items():
            a = np.asarray(v, float).reshape(-1)
            if a.shape != self.time.shape:
                raise ValueError(f"column '{k}' has {a.size} samples, time has {self.time.size}")
            cols[k] = a
        self.columns = cols
        self.units = {"time": "s", **dict(self.units)}

    @property
    def names(self) -> list[str]:
        return list(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column '{name}'; columns are {self.names}") from None

    def __contains__(self, name: str) -> bool:
        return name == "time" or name in self.columns

    def __len__(self) -> int:
        return self.time.size

    def final(self) -> dict[str, float]:
        return {k: float(v[-1]) for k, v in self.columns.items()}

    def select(self, names: Iterable[str]) -> "Trajectory":
        names = list(names)
        return Trajectory(self.time, {n: self[n] for n in names}, {n: self.units.get(n, "") for n in names},
                          dict(self.meta), self.status)

    # -- CSV -----------------------------------------------------------------
    def to_csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["time", *self.columns])
        data = np.column_stack([self.time, *self.columns.values()]) if self.columns else self.time[:, None]
        for row in data:
            w.writerow([repr(float(x)) for x in row])
        return buf.getvalue()

    def to_csv(self, path: str | Path) -> Path:
        """Write the CSV atomically (full ``repr`` precision: a round trip is exact)."""
        return atomic_write_text(path, self.to_csv_text())

    @classmethod
    def from_csv(cls, path: str | Path, *, units: Mapping[str, str] | None = None, meta: dict | None = None) -> "Trajectory":
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows or rows[0][0] != "time":
            raise ValueError(f"{path}: not a trajectory CSV (first column must be 'time')")
        header = rows[0]
        data = np.array([[float(x) for x in r] for r in rows[1:]], float).reshape(-1, len(header))
        cols = {h: data[:, i] for i, h in enumerate(header[1:], start=1)}
        return cls(data[:, 0], cols, dict(units or {}), dict(meta or {}))

    def to_json_summary(self) -> str:
        return json.dumps({"status": self.status, "meta": self.meta, "units": self.units}, indent=2, default=_json)


def _json(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path: str | Path, obj) -> Path:
    """Write ``obj`` as indented JSON, atomically (NumPy values converted)."""
    return atomic_write_text(path, json.dumps(obj, indent=2, default=_json, allow_nan=False) + "\n")
