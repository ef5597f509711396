"""Motion-capture markers: the :class:`MarkerData` record and its files, ``.trc`` (text) and C3D (through ezc3d).

Positions are in metres in world axes, ``positions[k, j]`` the marker ``names[j]``
at ``time[k]``; a marker that dropped out of a frame is NaN there.

``.trc`` (OpenSim's and most capture systems' text layout), tab-separated::

    PathFileType  4  (X/Y/Z)  <file name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    <rate>    <rate>      <N>        <M>         mm|cm|m <rate>      1                   <N>
    Frame#  Time  <marker 1>  ""  ""  <marker 2> ...
    ""      ""    X1  Y1  Z1  X2  Y2  Z2 ...
    <rows: frame number, time, 3 values per marker; a dropped-out marker's cells empty (or NaN)>

:func:`write_trc` writes every value with ``repr`` (it parses back to the
same double) in the units asked for (metres by default, so that a file
round-trips bit for bit), dropped-out markers as empty cells.

C3D stores points as 32-bit floats (relative precision 6e-8: 0.06 µm at 1 m):
:func:`write_c3d` writes millimetres, the convention; :func:`read_c3d`
honours the file's ``POINT:UNITS``.  ezc3d is the optional extra ``mocap``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from equipoise.errors import MotionFileError, PeerUnavailableError
from equipoise.results.atomic import atomic_output, atomic_write_text

TO_METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_HEADER_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
                "OrigDataStartFrame", "OrigNumFrames")


@dataclass(frozen=True, eq=False)
class MarkerData:
    """Marker trajectories: ``time`` (s, increasing, N), ``names`` (M), ``positions`` (N x M x 3, m), ``rate`` (Hz)."""

    time: np.ndarray
    names: tuple[str, ...]
    positions: np.ndarray
    rate: float
    source: str = ""

    def __post_init__(self):
        where = self.source or "markers"
        t = np.asarray(self.time, float).reshape(-1)
        names = tuple(str(n) for n in self.names)
        p = np.asarray(self.positions, float)
        if p.shape != (t.size, len(names), 3):
            raise MotionFileError(f"{where}: positions have shape {p.shape}, expected (frames, markers, 3) = "
                                  f"({t.size}, {len(names)}, 3)")
        if t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise MotionFileError(f"{where}: time must be finite and increasing, with at least one frame")
        bad = [n for n in names if not n or any(ch.isspace() for ch in n)]
        twice = sorted({n for n in names if names.count(n) > 1})
        if bad or twice:
            raise MotionFileError(f"{where}: marker names must be unique, non-empty and without blanks: "
                                  f"{bad or twice}")
        if np.any(np.isinf(p)):
            raise MotionFileError(f"{where}: marker positions must be finite or NaN (dropped out), got infinity")
        if not (math.isfinite(float(self.rate)) and float(self.rate) > 0):
            raise MotionFileError(f"{where}: rate must be a positive number of Hz, got {self.rate}")
        p = p.copy()
        p.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "rate", float(self.rate))

    @property
    def n_frames(self) -> int:
        return self.time.size

    def marker(self, name: str) -> np.ndarray:
        """The N x 3 positions of one marker (m)."""
        try:
            return self.positions[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"{self.source or 'markers'}: no marker '{name}'; markers are {list(self.names)}") from None

    def visible(self) -> np.ndarray:
        """N x M booleans: the marker was seen in the frame (all three coordinates are numbers)."""
        return np.all(np.isfinite(self.positions), axis=2)


def read_markers(path: str | Path) -> MarkerData:
    """Read a ``.trc`` or ``.c3d`` file by its suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".trc":
        return read_trc(path)
    if suffix == ".c3d":
        return read_c3d(path)
    raise MotionFileError(f"{path}: marker files are .trc or .c3d, got '{suffix or 'no suffix'}'")


# --- .trc -------------------------------------------------------------------------------------------------

def _number(text: str, where: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise MotionFileError(f"{where}: {what} is not a number: '{text}'") from None


def read_trc(path: str | Path) -> MarkerData:
    """Read a ``.trc`` file (module docstring); positions converted to metres."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise MotionFileError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise MotionFileError(f"{path}:1: not a .trc file (the first line must start with 'PathFileType')")
    keys, values = lines[1].split("\t"), lines[2].split("\t")
    keys = [k.strip() for k in keys]
    head = dict(zip(keys, (v.strip() for v in values)))
    for k in ("DataRate", "NumFrames", "NumMarkers", "Units"):
        if k not in head:
            raise MotionFileError(f"{path}:2: no '{k}' field in the header (fields: {', '.join(k for k in keys if k)})")
    units = head["Units"]
    if units not in TO_METRES:
        raise MotionFileError(f"{path}:3: Units must be one of {', '.join(TO_METRES)}, got '{units}'")
    rate = _number(head["DataRate"], f"{path}:3", "DataRate")
    n_frames = int(_number(head["NumFrames"], f"{path}:3", "NumFrames"))
    n_markers = int(_number(head["NumMarkers"], f"{path}:3", "NumMarkers"))
    label = [c.strip() for c in lines[3].split("\t")]
    if label[:2] != ["Frame#", "Time"]:
        raise MotionFileError(f"{path}:4: the marker line must start with 'Frame#' and 'Time', got {label[:2]}")
    names = [c for c in label[2:] if c]
    if len(names) != n_markers:
        raise MotionFileError(f"{path}:4: {len(names)} marker names for NumMarkers={n_markers}")
    time, rows = [], []
    width = 2 + 3 * n_markers
    for line_no, raw in enumerate(lines[5:], start=6):
        if not raw.strip():
            continue
        cells = raw.rstrip("\r\n").split("\t")
        if len(cells) > width and any(c.strip() for c in cells[width:]):
            raise MotionFileError(f"{path}:{line_no}: {len(cells) - 2} values for {n_markers} markers x 3")
        cells = (cells + [""] * width)[:width]  # a row may stop after its last seen marker
        time.append(_number(cells[1], f"{path}:{line_no}", "Time"))
        row = []
        for j, c in enumerate(cells[2:]):
            c = c.strip()
            what = f"{names[j // 3]}.{'XYZ'[j % 3]}"
            row.append(math.nan if c == "" or c.lower() == "nan" else _number(c, f"{path}:{line_no}", what))
        rows.append(row)
    if len(rows) != n_frames:
        raise MotionFileError(f"{path}: the header says NumFrames={n_frames} but the file has {len(rows)} rows"
                              + (" (truncated?)" if len(rows) < n_frames else ""))
    pos = np.array(rows, float).reshape(len(rows), n_markers, 3) * TO_METRES[units]
    return MarkerData(np.array(time), tuple(names), pos, rate, source=str(path))


def write_trc(markers: MarkerData, path: str | Path, *, units: str = "m") -> Path:
    """Write ``markers`` as a ``.trc`` file in ``units`` (``m``, ``cm`` or ``mm``), atomically."""
    path = Path(path)
    if units not in TO_METRES:
        raise ValueError(f"units must be one of {', '.join(TO_METRES)}, got '{units}'")
    n, m = markers.n_frames, len(markers.names)
    rate = repr(markers.rate)
    scale = TO_METRES[units]
    lines = ["\t".join(["PathFileType", "4", "(X/Y/Z)", path.name]),
             "\t".join(_HEADER_KEYS),
             "\t".join([rate, rate, str(n), str(m), units, rate, "1", str(n)]),
             "\t".join(["Frame#", "Time", *(f"{name}\t\t" for name in markers.names)]).rstrip("\t"),
             "\t".join(["", "", *(f"{a}{j + 1}" for j in range(m) for a in "XYZ")]),
             ""]
    for k in range(n):
        p = markers.positions[k] if scale == 1.0 else markers.positions[k] / scale
        cells = ["" if math.isnan(x) else repr(float(x)) for x in p.reshape(-1)]
        lines.append("\t".join([str(k + 1), repr(float(markers.time[k])), *cells]))
    return atomic_write_text(path, "\n".join(lines) + "\n")


# --- C3D --------------------------------------------------------------------------------------------------

def _ezc3d():
    try:
        import ezc3d
    except ImportError:
        raise PeerUnavailableError("reading and writing C3D needs ezc3d (pip install 'equipoise[mocap]')") from None
    return ezc3d


def read_c3d(path: str | Path) -> MarkerData:
    """Read the points of a C3D file (ezc3d): labels, rate, ``POINT:UNITS``; dropped-out points are NaN."""
    ezc3d = _ezc3d()
    path = Path(path)
    if not path.is_file():
        raise MotionFileError(f"{path}: no such file")
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises plain RuntimeErrors for files it cannot parse
        raise MotionFileError(f"{path}: not a readable C3D file ({exc})") from None
    point = c3d["parameters"]["POINT"]
    units = [str(u).strip() for u in point.get("UNITS", {}).get("value", [])]
    if not units or units[0] not in TO_METRES:
        raise MotionFileError(f"{path}: POINT:UNITS must be one of {', '.join(TO_METRES)}, got {units or 'nothing'}")
    rate = float(np.asarray(point["RATE"]["value"]).reshape(-1)[0])
    names = tuple(str(n).strip() for n in point["LABELS"]["value"])
    pts = np.asarray(c3d["data"]["points"], float)  # 4 x M x N, homogeneous
    if pts.shape[1] != len(names):
        raise MotionFileError(f"{path}: {pts.shape[1]} points for {len(names)} POINT:LABELS")
    pos = np.transpose(pts[:3], (2, 1, 0)) * TO_METRES[units[0]]
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], float)
    if residuals.size == pos.shape[0] * pos.shape[1]:
        pos[np.transpose(residuals.reshape(len(names), -1)) < 0] = np.nan  # a negative residual: not seen
    first = int(c3d["header"]["points"]["first_frame"])
    time = (first + np.arange(pos.shape[0])) / rate
    return MarkerData(time, names, pos, rate, source=str(path))


def write_c3d(markers: MarkerData, path: str | Path) -> Path:
    """Write ``markers`` as a C3D file in millimetres (ezc3d), atomically.

    C3D has no time column: frames are at ``first_frame / rate`` plus
    multiples of ``1 / rate``, so ``markers.time`` must be that grid.
    """
    ezc3d = _ezc3d()
    path = Path(path)
    first = round(float(markers.time[0]) * markers.rate)
    grid = (first + np.arange(markers.n_frames)) / markers.rate
    if not np.allclose(markers.time, grid, rtol=0, atol=1e-6 / markers.rate):
        raise ValueError(f"{path}: C3D frames are evenly spaced at 1/rate from a whole frame: time is not "
                         f"(k + {first}) / {markers.rate:g} Hz")
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [markers.rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(markers.names)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    pts = np.ones((4, len(markers.names), markers.n_frames))
    pts[:3] = np.transpose(markers.positions, (2, 1, 0)) / TO_METRES["mm"]
    c3d["data"]["points"] = pts
    if first:
        c3d["header"]["points"]["first_frame"] = first
    with atomic_output(path) as tmp:
        c3d.write(str(tmp))
    return path


def marker_data(time: Sequence[float], names: Sequence[str], positions, *, rate: float | None = None) -> MarkerData:
    """A :class:`MarkerData` from arrays; ``rate`` defaults to the reciprocal of the (even) time step."""
    t = np.asarray(time, float).reshape(-1)
    if rate is None:
        if t.size < 2:
            raise ValueError("the rate of a single frame cannot be inferred: give rate=")
        rate = 1.0 / float(np.mean(np.diff(t)))
    return MarkerData(t, tuple(names), positions, rate)
