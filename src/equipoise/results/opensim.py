"""OpenSim storage files (``.sto`` / ``.mot``) of a :class:`~equipoise.results.Trajectory`.

The header is the one OpenSim's ``Storage`` writes for a version-1 file, which
every OpenSim tool reads (the GUI's *File > Load Motion*, the IK / ID tools
through ``Storage``, and OpenSim 4's ``STOFileAdapter`` / ``TimeSeriesTable``,
which reads version-1 files as ``DataType=double``)::

    <name>
    version=1
    nRows=<number of data rows>
    nColumns=<number of columns, time included>
    inDegrees=yes|no
    equipoise_status=<status>
    equipoise_units=<JSON object: column -> unit>
    equipoise_meta=<JSON object: the trajectory's metadata>
    endheader
    time<TAB>label<TAB>label ...
    <time><TAB><value> ...

The three ``equipoise_*`` lines are description lines: OpenSim's ``Storage``
skips them and ``STOFileAdapter`` keeps them as table metadata; equipoise
reads them back so that nothing is lost.  Labels may not contain whitespace
(``Storage`` splits the label line on blanks) and values must be finite.

Exactness
---------
Every number is written with Python's ``repr``: the shortest decimal that
parses back (``strtod``/``std::stod``, correctly rounded) to the same IEEE
double, so a file written with ``inDegrees=no`` round-trips bit for bit.
With ``inDegrees=yes`` (the default for ``.mot``), columns in ``rad``,
``rad/s`` or ``rad/s²`` are written in degrees, ``d = fl(x·(180/π))``, and read
back as ``fl(d / (180/π))``.  The degree values in the file are exact; the
two roundings of the unit conversion give ``|x' - x| <= 2⁻⁵² |x|``, i.e. at
most one unit in the last place (``numpy.spacing(|x|)``); about 91 % of values
come back bit-identical.  Translational and other columns are never
converted.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from equipoise.results.atomic import atomic_write_text
from equipoise.results.jsonable import json_default
from equipoise.errors import StorageFormatError

RAD_TO_DEG = 180.0 / math.pi
ANGULAR_UNITS = {"rad": "deg", "rad/s": "deg/s", "rad/s²": "deg/s²", "rad/s^2": "deg/s^2"}
_DEGREE_UNITS = {v: k for k, v in ANGULAR_UNITS.items()}
_KEYS = ("equipoise_status", "equipoise_units", "equipoise_meta")


def check_sto_labels(names) -> None:
    """Raise ``ValueError`` unless every name can be an OpenSim column label (non-empty, no whitespace)."""
    bad = [n for n in names if not n or any(ch.isspace() for ch in n)]
    if bad:
        raise ValueError(f"OpenSim column labels cannot contain whitespace: {bad}")


def write_sto(traj, path: str | Path, *, in_degrees: bool | None = None, name: str | None = None,
              columns: Sequence[str] | None = None) -> Path:
    """Write ``traj`` as an OpenSim storage file, atomically.

    ``in_degrees`` defaults to ``True`` for ``.mot`` (OpenSim's convention for
    joint angles) and ``False`` for ``.sto``.  ``columns`` selects and orders
    the columns (default: all).  ``name`` is the header's first line (default:
    the model's name, else the file's stem).
    """
    path = Path(path)
    if in_degrees is None:
        in_degrees = path.suffix.lower() == ".mot"
    names = list(traj.names if columns is None else columns)
    for n in names:
        traj[n]  # KeyError naming the columns if absent
    check_sto_labels(names)
    name = str(name or traj.meta.get("model") or path.stem)
    if "\n" in name or "=" in name or name.strip() in ("", "endheader"):
        raise ValueError(f"OpenSim storage name must be one line without '=', got {name!r}")
    units = {"time": traj.units.get("time", "s")}
    data = [traj.time]
    for n in names:
        u = traj.units.get(n, "")
        v = traj[n]
        if in_degrees and u in ANGULAR_UNITS:
            with np.errstate(over="ignore"):  # an overflow is reported below as a non-finite value
                v, u = v * RAD_TO_DEG, ANGULAR_UNITS[u]
        data.append(v)
        units[n] = u
    table = np.column_stack(data)
    if not np.all(np.isfinite(table)):
        raise ValueError(f"{path}: OpenSim storage files cannot hold non-finite values")
    lines = [
        name,
        "version=1",
        f"nRows={table.shape[0]}",
        f"nColumns={table.shape[1]}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        f"equipoise_status={traj.status}",
        "equipoise_units=" + json.dumps(units, ensure_ascii=True),
        "equipoise_meta=" + json.dumps(traj.meta, ensure_ascii=True, default=json_default),
        "endheader",
        "\t".join(["time", *names]),
    ]
    lines += ["\t".join(repr(float(x)) for x in row) for row in table]
    return atomic_write_text(path, "\n".join(lines) + "\n")



@dataclass(frozen=True, eq=False)
class StorageTable:
    """The parts of a ``.sto``/``.mot`` file: header ``key=value`` lines, title, column labels, data."""

    title: str | None
    header: dict
    labels: list
    table: np.ndarray
    lines: tuple = ()  # the file's line number (1-based, blank lines counted) of each row of ``table``


def parse_storage(path: str | Path) -> StorageTable:
    """Parse an OpenSim storage file (version 0 or 1 header, tab- or blank-separated columns).

    The one parser of the format: :func:`read_sto` and the follow-mocap
    reader (:mod:`equipoise.prediction.mocap`) both build on it.  Errors name the
    file and line (blank lines counted).  Column labels must be unique, and
    ``nRows``/``nColumns``, when the header gives them, must match the data
    (a truncated file is refused).
    """
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except UnicodeDecodeError as exc:
        raise StorageFormatError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    header: dict[str, str] = {}
    title = None
    for i, raw in enumerate(lines):
        line = raw.strip()
        if line.lower() == "endheader":
            end = i
            break
        if not line:
            continue
        if "=" in line:
            key, value = line.split("=", 1)
            header[key.strip()] = value.strip()
        elif title is None:
            title = line
    else:
        raise StorageFormatError(f"{path}: no 'endheader' line: not an OpenSim storage file")
    body = [(k + 1, ln) for k, ln in enumerate(lines[end + 1:], start=end + 1) if ln.strip()]
    if not body:
        raise StorageFormatError(f"{path}: no column labels after 'endheader'")
    label_line, first = body[0]
    labels = [x.strip() for x in (first.split("\t") if "\t" in first else first.split())]
    if labels[0].lower() != "time":
        raise StorageFormatError(f"{path}:{label_line}: the first column must be 'time', got '{labels[0]}'")
    twice = sorted({lab for lab in labels if labels.count(lab) > 1})
    if twice:
        raise StorageFormatError(f"{path}:{label_line}: column labels given more than once: {', '.join(twice)}")
    values = []
    for line_no, ln in body[1:]:
        cells = ln.split()
        if len(cells) != len(labels):
            raise StorageFormatError(f"{path}:{line_no}: {len(cells)} values for {len(labels)} columns")
        try:
            values.append([float(x) for x in cells])
        except ValueError as exc:
            raise StorageFormatError(f"{path}:{line_no}: {exc}") from None
    table = np.array(values, float).reshape(-1, len(labels))
    for key, n in (("nRows", table.shape[0]), ("nColumns", table.shape[1])):
        if key in header:
            try:
                ok = int(header[key]) == n
            except ValueError:
                raise StorageFormatError(f"{path}: {key}={header[key]} is not a whole number") from None
            if not ok:
                raise StorageFormatError(f"{path}: the header says {key}={header[key]} but the file has {n}"
                                         + (" (truncated?)" if key == "nRows" and n < int(header[key]) else ""))
    return StorageTable(title, header, labels, table, tuple(k for k, _ in body[1:]))


def read_sto(path: str | Path, *, angles: Sequence[str] | None = None) -> tuple:
    """Read an OpenSim ``.sto`` / ``.mot`` file: ``(time, columns, units, meta, status)``.

    Version 0 or 1 header, tab- or blank-separated.

    A file written by equipoise comes back with its units, metadata and status,
    angles in radians.  For other files with ``inDegrees=yes``, name the
    angular columns in ``angles`` to have them converted to radians; other
    columns are returned as stored, without units.
    """
    st = parse_storage(path)
    path, header, title, labels, table = Path(path), st.header, st.title, st.labels, st.table
    in_degrees = header.get("inDegrees", "no").lower() == "yes"
    ours = "equipoise_units" in header
    units = json.loads(header["equipoise_units"]) if ours else {}
    if ours:
        meta = json.loads(header.get("equipoise_meta", "{}"))
    else:
        meta = {"source": str(path), "versions": None,
                "opensim_header": {"name": title, **{k: v for k, v in header.items() if k not in _KEYS}}}
    to_radians = set(angles or ())
    unknown = to_radians - set(labels[1:])
    if unknown:
        raise KeyError(f"{path}: no columns {sorted(unknown)} to convert; columns are {labels[1:]}")
    cols = {}
    for j, lab in enumerate(labels[1:], start=1):
        v = table[:, j]
        u = units.get(lab, "")
        if in_degrees and (u in _DEGREE_UNITS or lab in to_radians):
            v = v / RAD_TO_DEG
            units[lab] = _DEGREE_UNITS.get(u, "rad")
        cols[lab] = v
    return table[:, 0], cols, units, meta, header.get("equipoise_status", "success")
