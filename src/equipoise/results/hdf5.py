"""HDF5 files of a :class:`~equipoise.results.Trajectory` (h5py).

Layout (readable from MATLAB's ``h5read``, pandas or h5py without equipoise):

* ``/time``: float64 vector, attribute ``unit = "s"``;
* ``/columns/<name>``: one float64 vector per column, in the trajectory's
  order (the group tracks creation order), attribute ``unit``;
* root attributes: ``format = "equipoise-trajectory"``, ``format_version``,
  ``status``, ``meta`` (the metadata as a JSON string), ``columns`` (the
  ordered column names as a JSON list).

Values are stored as IEEE float64, so a round trip is bit-exact; the file is
written to a temporary name and renamed (atomic).
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from equipoise.results.atomic import atomic_output
from equipoise.results.jsonable import json_default

FORMAT = "equipoise-trajectory"
FORMAT_VERSION = 1


def write_hdf5(traj, path: str | Path) -> Path:
    """Write ``traj`` to ``path`` (``.h5``) atomically."""
    bad = [n for n in traj.names if "/" in n]
    if bad:
        raise ValueError(f"HDF5 column names cannot contain '/': {bad}")
    path = Path(path)
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["status"] = traj.status
            f.attrs["meta"] = json.dumps(traj.meta, default=json_default)
            f.attrs["columns"] = json.dumps(traj.names)
            t = f.create_dataset("time", data=traj.time, dtype="f8")
            t.attrs["unit"] = traj.units.get("time", "s")
            g = f.create_group("columns", track_order=True)
            for name, arr in traj.columns.items():
                d = g.create_dataset(name, data=arr, dtype="f8")
                d.attrs["unit"] = traj.units.get(name, "")
    return path


def read_hdf5(path: str | Path) -> tuple:
    """Read a file written by :func:`write_hdf5`: ``(time, columns, units, meta, status)``."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path}: not an equipoise trajectory file (format attribute "
                             f"{f.attrs.get('format')!r})")
        version = int(f.attrs["format_version"])
        if version > FORMAT_VERSION:
            raise ValueError(f"{path}: format version {version} is newer than this equipoise reads "
                             f"({FORMAT_VERSION})")
        names = json.loads(f.attrs["columns"])
        g = f["columns"]
        missing = [n for n in names if n not in g]
        if missing:
            raise ValueError(f"{path}: columns listed but not stored: {missing}")
        cols = {n: np.asarray(g[n][()], float) for n in names}
        units = {n: str(g[n].attrs.get("unit", "")) for n in names}
        units["time"] = str(f["time"].attrs.get("unit", "s"))
        return (np.asarray(f["time"][()], float), cols, units, json.loads(f.attrs["meta"]),
                str(f.attrs["status"]))
