"""The states file that OpenSim and Moco read as *states* (``states.sto``).

``trajectory.sto`` keeps equipoise's own column names (``theta1``,
``theta1_dot``), which OpenSim's ``TimeSeriesTable`` reads but which its
state-aware readers do not recognise: ``MocoTrajectory`` wants the ``num_*``
header keys, and ``StatesTrajectory.createFromStatesTable`` matches columns by
state path, so a ``_dot`` column is not a speed to it.  This file names every
column by its OpenSim state path::

    /jointset/<joint>/<coordinate>/value     rad or m
    /jointset/<joint>/<coordinate>/speed     rad/s or m/s

with the joint of a body coordinate ``c`` named ``c`` (equipoise's joints have
one coordinate each, named after the joint) and an equipment coordinate
``<item>.<c>`` under the item's joint, ``/jointset/<item>/<c>``: the
spring-mass-damper's slider is ``/jointset/smd/r/value``.

The header is the one Moco's ``MocoTrajectory::write`` produces (through
``STOFileAdapter``, version 3): ``DataType=double``, ``version=3``,
``OpenSimVersion``, ``inDegrees=no`` and the six counts ``num_states``,
``num_controls``, ``num_multipliers``, ``num_derivatives``, ``num_slacks``,
``num_parameters``, whose sum Moco checks against the number of columns.
Only states are written (no controls), so ``num_states`` is the number of
columns after ``time``.  Values are written with ``repr``: they parse back to
the same doubles.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from equipoise.results.atomic import atomic_write_text
from equipoise.results.opensim import check_sto_labels

# The OpenSim release whose file layout this follows (Moco is part of OpenSim since 4.1).
OPENSIM_VERSION = "4.6"
_COUNTS = ("num_controls", "num_derivatives", "num_multipliers", "num_parameters", "num_slacks")


def coordinate_path(coordinate: str) -> str:
    """The OpenSim path of a coordinate: ``/jointset/c/c`` for a body joint, ``/jointset/item/c`` for equipment."""
    joint, _, name = coordinate.partition(".")
    return f"/jointset/{joint}/{name or joint}"


def state_labels(coordinates: Sequence[str]) -> list[str]:
    """The state column labels of ``coordinates``: each coordinate's ``/value`` then its ``/speed``."""
    labels = []
    for c in coordinates:
        p = coordinate_path(c)
        labels += [f"{p}/value", f"{p}/speed"]
    return labels


def write_states_sto(traj, path: str | Path, *, coordinates: Sequence[str] | None = None,
                     name: str | None = None) -> Path:
    """Write the coordinates of ``traj`` and their rates as an OpenSim/Moco states file, atomically.

    ``coordinates`` defaults to ``traj.meta["coordinates"]``; each needs the
    columns ``c`` and ``c_dot``.  Angles stay in radians (``inDegrees=no``,
    as Moco requires).  ``name`` is the header's first line (default: the
    model's name, else the file's stem).
    """
    path = Path(path)
    coords = list(traj.meta.get("coordinates", []) if coordinates is None else coordinates)
    if not coords:
        raise ValueError(f"{path}: no coordinates to write as OpenSim states")
    missing = [n for c in coords for n in (c, c + "_dot") if n not in traj]
    if missing:
        raise KeyError(f"{path}: the trajectory has no columns {missing} for its OpenSim states")
    labels = state_labels(coords)
    check_sto_labels(labels)
    if len(set(labels)) != len(labels):
        raise ValueError(f"{path}: coordinates {coords} map to the same OpenSim state path twice")
    name = str(name or traj.meta.get("model") or path.stem)
    if "\n" in name or "=" in name or name.strip() in ("", "endheader"):
        raise ValueError(f"OpenSim storage name must be one line without '=', got {name!r}")
    table = np.column_stack([traj.time] + [traj[n] for c in coords for n in (c, c + "_dot")])
    if not np.all(np.isfinite(table)):
        raise ValueError(f"{path}: OpenSim states files cannot hold non-finite values")
    lines = [name, "DataType=double", "version=3", f"OpenSimVersion={OPENSIM_VERSION}", "inDegrees=no",
             *(f"{k}=0" for k in _COUNTS), f"num_states={len(labels)}", "endheader",
             "\t".join(["time", *labels])]
    lines += ["\t".join(repr(float(x)) for x in row) for row in table]
    return atomic_write_text(path, "\n".join(lines) + "\n")
