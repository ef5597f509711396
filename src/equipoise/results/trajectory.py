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

Other formats (all written atomically, all read back exactly):
:mod:`.hdf5` (``.h5``: columns, units, meta and status),
:mod:`.opensim` (``.sto`` / ``.mot``, OpenSim's Storage header).
:meth:`Trajectory.save` and :meth:`Trajectory.load` pick the format from the
file's suffix.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import platform
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from equipoise.results.atomic import atomic_write_text
from equipoise.results.jsonable import json_default
from equipoise.results.names import column_clashes
from equipoise.errors import InputError

WRENCH_COMPONENTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
WRENCH_UNITS = ("N", "N", "N", "N·m", "N·m", "N·m")


def contract_columns(names: Sequence[str], units: Mapping[str, Sequence[str]], Q, V, A,
                     items: Sequence[str] = (), W=None) -> tuple[dict, dict]:
    """The columns and units of the ``trajectory.csv`` contract (module docstring), in its order.

    ``names``: coordinates in model order, ``units[c]`` their (value, rate,
    acceleration) units; ``Q, V, A``: one row per coordinate; ``items``: the
    equipment names, ``W``: their wrenches on the body, 6 rows per item
    (Fx, Fy, Fz, Mx, My, Mz).  Every producer (simulation, co-simulation,
    driven solves, prediction) builds its columns here.
    """
    clash = column_clashes(names, items)
    if clash:  # a dict would keep one of two same-named columns and drop the other without a word
        raise InputError("; ".join(clash))
    cols, out = {}, {}
    for i, c in enumerate(names):
        for suffix, arr, u in (("", Q[i], units[c][0]), ("_dot", V[i], units[c][1]), ("_ddot", A[i], units[c][2])):
            cols[c + suffix], out[c + suffix] = arr, u
    for k, item in enumerate(items):
        for j, (comp, u) in enumerate(zip(WRENCH_COMPONENTS, WRENCH_UNITS)):
            cols[f"{item}.{comp}"], out[f"{item}.{comp}"] = W[6 * k + j], u
    return cols, out


@dataclass(eq=False)
class Trajectory:
    """Sampled results on a time grid.

    ``columns`` maps a name to a 1-D array of the same length as ``time``;
    ``units`` gives each column's unit; ``meta`` holds model, options,
    versions and solver statistics; ``status`` is ``"success"`` unless the
    producer says otherwise.

    ``meta`` is JSON data: it is normalised through JSON on construction
    (tuples become lists, NumPy values plain numbers), so that every file
    format gives back exactly what was saved.  ``meta["versions"]`` is filled
    with the installed versions of equipoise, CasADi, NumPy and Python
    (:func:`package_versions`) unless the producer or a loaded file gives it.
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
            if not isinstance(k, str) or not k or k == "time":
                raise ValueError(f"column names must be non-empty strings other than 'time', got {k!r}")
            a = np.asarray(v, float).reshape(-1)
            if a.shape != self.time.shape:
                raise ValueError(f"column '{k}' has {a.size} samples, time has {self.time.size}")
            cols[k] = a
        self.columns = cols
        self.units = {"time": "s", **{str(k): str(v) for k, v in dict(self.units).items()}}
        if not isinstance(self.status, str) or not self.status:
            raise ValueError(f"status must be a non-empty string, got {self.status!r}")
        meta = json.loads(json.dumps(dict(self.meta), default=json_default))
        if "versions" not in meta:
            meta["versions"] = package_versions()
        self.meta = meta

    @property
    def ok(self) -> bool:
        """Whether the producer reported success."""
        return self.status == "success"

    @property
    def solver_stats(self) -> dict:
        """Solver statistics (``meta["solver"]``; empty if the producer gave none)."""
        return dict(self.meta.get("solver") or {})

    @property
    def versions(self) -> dict:
        """Package versions of the run that produced this result (``meta["versions"]``)."""
        return dict(self.meta.get("versions") or {})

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
    def from_csv(cls, path: str | Path, *, units: Mapping[str, str] | None = None, meta: dict | None = None,
                 status: str = "success") -> "Trajectory":
        """Read a CSV written by :meth:`to_csv` (bit-exact values).

        A CSV holds no units or metadata: pass them (e.g. from the run's
        ``summary.json``).  Without ``meta`` the versions are unknown and
        recorded as ``None`` rather than as this session's.
        """
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows or not rows[0] or rows[0][0] != "time":
            raise ValueError(f"{path}: not a trajectory CSV (first column must be 'time')")
        header = rows[0]
        bad = [i + 2 for i, r in enumerate(rows[1:]) if len(r) != len(header)]
        if bad:
            raise ValueError(f"{path}: rows {bad[:5]} have a different number of fields than the header")
        data = np.array([[float(x) for x in r] for r in rows[1:]], float).reshape(-1, len(header))
        cols = {h: data[:, i] for i, h in enumerate(header[1:], start=1)}
        meta = {"source": str(path), "versions": None} if meta is None else dict(meta)
        return cls(data[:, 0], cols, dict(units or {}), meta, status)

    # -- every format --------------------------------------------------------
    def save(self, path: str | Path, **options) -> Path:
        """Write to ``path`` in the format its suffix names: ``.csv``, ``.h5``/``.hdf5``, ``.sto``, ``.mot``.

        ``options`` go to the format's writer (e.g. ``in_degrees=`` for
        ``.sto``/``.mot``).  Every write is atomic.
        """
        suffix = Path(path).suffix.lower()
        if suffix == ".csv":
            return self.to_csv(path, **options)
        if suffix in (".h5", ".hdf5"):
            from equipoise.results.hdf5 import write_hdf5

            return write_hdf5(self, path, **options)
        if suffix in (".sto", ".mot"):
            from equipoise.results.opensim import write_sto

            return write_sto(self, path, **options)
        raise ValueError(f"{path}: unknown result format '{suffix}' (use .csv, .h5, .sto or .mot)")

    @classmethod
    def load(cls, path: str | Path, **options) -> "Trajectory":
        """Read a result file written by :meth:`save` (format from the suffix)."""
        suffix = Path(path).suffix.lower()
        if suffix == ".csv":
            return cls.from_csv(path, **options)
        if suffix in (".h5", ".hdf5"):
            from equipoise.results.hdf5 import read_hdf5

            return cls(*read_hdf5(path, **options))
        if suffix in (".sto", ".mot"):
            from equipoise.results.opensim import read_sto

            return cls(*read_sto(path, **options))
        raise ValueError(f"{path}: unknown result format '{suffix}' (use .csv, .h5, .sto or .mot)")

    def to_json_summary(self) -> str:
        return json.dumps({"status": self.status, "meta": self.meta, "units": self.units}, indent=2, default=json_default)


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str | None], ...]:
    out = []
    for dist in ("equipoise", "casadi", "numpy"):
        try:
            out.append((dist, metadata.version(dist)))
        except metadata.PackageNotFoundError:
            out.append((dist, None))
    out.append(("python", platform.python_version()))
    return tuple(out)


def package_versions() -> dict[str, str | None]:
    """Versions of equipoise, CasADi, NumPy and Python in this process (``None``: not installed)."""
    return dict(_versions())
