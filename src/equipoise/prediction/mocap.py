"""Reference motions to track: CSV (``trajectory.csv`` layout) and OpenSim ``.sto`` / ``.mot``.

A small reader for what follow-mocap needs (the storage format itself is parsed by
:func:`equipoise.results.opensim.parse_storage`, shared with :func:`~equipoise.results.opensim.read_sto`):

* CSV: a header row whose first column is ``time``; values in SI (rad, m);
* OpenSim storage (``.sto``, ``.mot``): header lines up to ``endheader``
  (``inDegrees=yes|no`` is honoured; when absent, a rotational coordinate
  read from it may not exceed 2π: degrees or radians cannot be told), a row of
  tab-separated column labels whose first is ``time``, then the rows.

Column lookup accepts a coordinate's bare name (``theta1``) and OpenSim's
state paths (``/jointset/<joint>/theta1/value``).  With ``inDegrees=yes``
the rotational coordinates are converted to radians when they are read for a
model (:meth:`MotionData.values` with ``rotational=True``), as OpenSim does:
translational coordinates stay in metres.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from equipoise.results.opensim import StorageFormatError, parse_storage
from equipoise.errors import MotionFileError



@dataclass(frozen=True, eq=False)
class MotionData:
    """Sampled coordinates: ``time`` (s, increasing) and named columns, as stored in the file."""

    time: np.ndarray
    columns: dict[str, np.ndarray]
    in_degrees: bool = False
    source: str = ""
    units_known: bool = True  # False: the file does not say whether its angles are degrees
    lines: tuple = ()         # the file's line of each sample (blank lines counted), for messages

    def _where(self, k: int) -> str:
        return f"{self.source or 'motion'}:{self.lines[k]}" if k < len(self.lines) else (self.source or "motion")

    def __post_init__(self):
        t = np.asarray(self.time, float).reshape(-1)
        if t.size < 2:
            raise MotionFileError(f"{self.source or 'motion'}: time must have at least 2 samples, got {t.size}")
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise MotionFileError(f"{self._where(int(bad[0]))}: time is not a finite number ({t[bad[0]]})")
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            k = int(back[0]) + 1
            raise MotionFileError(f"{self._where(k)}: time {t[k]:g} s is not increasing (the row before has "
                                  f"{t[k - 1]:g} s)")
        object.__setattr__(self, "time", t)
        cols = {}
        for k, v in self.columns.items():
            a = np.asarray(v, float).reshape(-1)
            if a.size != t.size:
                raise MotionFileError(f"{self.source}: column '{k}' has {a.size} samples, time has {t.size}")
            cols[k] = a
        object.__setattr__(self, "columns", cols)

    def column_for(self, coordinate: str) -> str | None:
        """The label that holds ``coordinate`` (bare name or an OpenSim state path), or ``None``."""
        if coordinate in self.columns:
            return coordinate
        for label in self.columns:
            parts = [p for p in label.split("/") if p]
            if len(parts) >= 2 and parts[-1] == "value" and parts[-2] == coordinate:
                return label
            if parts and parts[-1] == coordinate:
                return label
        return None

    def values(self, coordinate: str, times, *, rotational: bool) -> np.ndarray:
        """``coordinate`` at ``times`` (not-a-knot cubic spline through the samples), in SI units."""
        label = self.column_for(coordinate)
        if label is None:
            raise KeyError(f"{self.source}: no column for coordinate '{coordinate}'")
        y = self.columns[label]
        bad = np.flatnonzero(~np.isfinite(y))
        if bad.size:
            raise MotionFileError(f"{self._where(int(bad[0]))}: column '{label}' is not a finite number "
                                  f"({y[bad[0]]})")
        if rotational and not self.units_known and float(np.max(np.abs(y))) > 2 * np.pi:
            raise MotionFileError(f"{self.source}: column '{label}' reaches {float(np.max(np.abs(y))):.4g}, more "
                                  f"than 2π, and the header does not say inDegrees: add inDegrees=yes if the "
                                  f"angles are degrees (inDegrees=no if radians)")
        scale = np.pi / 180.0 if (self.in_degrees and rotational) else 1.0
        t = np.asarray(times, float)
        if t.min() < self.time[0] - 1e-12 or t.max() > self.time[-1] + 1e-12:
            raise ValueError(f"{self.source}: times [{t.min()}, {t.max()}] s lie outside the data "
                             f"[{self.time[0]}, {self.time[-1]}] s")
        return scale * CubicSpline(self.time, y)(t)


def _floats(row, where: str) -> list[float]:
    try:
        return [float(x) for x in row]
    except ValueError as exc:
        raise MotionFileError(f"{where}: {exc}") from None


def _motion(labels, rows, path: Path, in_degrees: bool) -> MotionData:
    """:class:`MotionData` from column ``labels`` (``time`` first) and ``(line, cells)`` rows."""
    values = []
    for k, r in rows:
        vals = _floats(r, f"{path}:{k}")
        if len(vals) != len(labels):
            raise MotionFileError(f"{path}:{k}: {len(vals)} values for {len(labels)} columns")
        values.append(vals)
    return _from_table(labels, np.array(values, float).reshape(-1, len(labels)), in_degrees, path,
                       lines=tuple(k for k, _ in rows))


def _from_table(labels, table: np.ndarray, in_degrees: bool, path: Path, *, units_known: bool = True,
                lines: tuple = ()) -> MotionData:
    twice = sorted({lab for lab in labels if labels.count(lab) > 1})
    if twice:  # a dict would keep the last of two same-named columns: the wrong data, silently
        raise MotionFileError(f"{path}: column labels given more than once: {', '.join(twice)}")
    return MotionData(table[:, 0], {lab: table[:, i] for i, lab in enumerate(labels[1:], 1)}, in_degrees, str(path),
                      units_known, lines)


def read_storage(path: str | Path) -> MotionData:
    """An OpenSim ``.sto`` / ``.mot`` file (parsed by :func:`equipoise.results.opensim.parse_storage`)."""
    path = Path(path)
    try:
        st = parse_storage(path)
    except StorageFormatError as exc:
        raise MotionFileError(str(exc)) from None
    flags = {k.lower(): v.lower() for k, v in st.header.items()}
    in_degrees = flags.get("indegrees")
    if in_degrees not in ("yes", "no", None):
        raise MotionFileError(f"{path}: inDegrees must be yes or no, got '{st.header.get('inDegrees', in_degrees)}'")
    return _from_table(st.labels, st.table, in_degrees == "yes", path, units_known=in_degrees is not None,
                       lines=st.lines)


def read_csv(path: str | Path) -> MotionData:
    """A CSV whose first column is ``time`` (SI units, as ``trajectory.csv``)."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            rows = [(reader.line_num, r) for r in reader if r]  # the file's line: blank lines counted
    except (UnicodeDecodeError, csv.Error) as exc:
        raise MotionFileError(f"{path}: not a CSV text file ({exc})") from None
    if not rows or rows[0][1][0].strip() != "time":
        raise MotionFileError(f"{path}: the first column of the header must be 'time'")
    return _motion([h.strip() for h in rows[0][1]], rows[1:], path, False)


def read_motion(path: str | Path) -> MotionData:
    """A reference motion from ``.sto``, ``.mot`` or ``.csv`` (by suffix)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such motion file: {path}")
    suffix = path.suffix.lower()
    if suffix in (".sto", ".mot"):
        return read_storage(path)
    if suffix == ".csv":
        return read_csv(path)
    raise MotionFileError(f"{path}: unknown motion format '{suffix}' (use .csv, .sto or .mot)")
