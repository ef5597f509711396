"""Names that every result writer accepts, checked before a run starts.

A model's and its items' names become column labels (``theta1``,
``theta1_dot``, ``smd.Fx``, ``tau_theta1``), an HDF5 path
(``/columns/<name>``), an OpenSim header line and CSV header cells.  Each
writer refuses what it cannot hold, but only when it is reached, after the
run and after the files before it were written.  :func:`name_problems`
applies every writer's rule at once, and the derived columns' too (a joint
named ``a_dot`` next to a joint ``a`` would silently replace ``a``'s rate).
"""

from __future__ import annotations

import re
from typing import Sequence

WRENCH_COMPONENTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
DERIVED_SUFFIXES = ("", "_dot", "_ddot")
# whitespace (OpenSim labels), '/' (HDF5 paths), '=' (OpenSim header lines), CSV quoting and control characters
_FORBIDDEN = re.compile(r"[\s/=,\"'\\\x00-\x1f\x7f]")


def name_rule_problem(name: str) -> str | None:
    """Why no writer-safe name is ``name``, or ``None``."""
    if not isinstance(name, str) or not name:
        return "a name must not be empty"
    bad = sorted(set(_FORBIDDEN.findall(name)))
    if bad:
        return (f"name {name!r} holds {', '.join(repr(c) for c in bad)}: result files cannot hold it "
                f"(no whitespace, '/', '=', ',', quotes or backslashes)")
    if name.lower() == "endheader":
        return f"name {name!r} is reserved by the OpenSim storage format"
    return None


def result_columns(coordinates: Sequence[str], items: Sequence[str] = (), torques: Sequence[str] = ()) -> list[str]:
    """Every column a run writes, in order, duplicates kept (``time`` first)."""
    cols = ["time"] + [c + s for c in coordinates for s in DERIVED_SUFFIXES]
    cols += [f"{e}.{k}" for e in items for k in WRENCH_COMPONENTS]
    cols += [f"tau_{j}" for j in torques]
    return cols


def name_problems(*, model: str | None, coordinates: Sequence[str], items: Sequence[str] = (),
                  torques: Sequence[str] = ()) -> list[str]:
    """Every reason the writers would refuse these names, or collide their columns; ``[]`` when none."""
    out = []
    if model is not None and (p := name_rule_problem(model)):
        out.append(f"model: {p}")
    for kind, names in (("coordinate", coordinates), ("equipment", items)):
        for n in names:
            for part in (n.split(".") if kind == "coordinate" else [n]):
                if p := name_rule_problem(part):
                    out.append(f"{kind} {n!r}: {p}")
    return out + column_clashes(coordinates, items, torques)


def column_clashes(coordinates: Sequence[str], items: Sequence[str] = (), torques: Sequence[str] = ()) -> list[str]:
    """One message per result column that these names would make more than once."""
    seen: dict[str, int] = {}
    for c in result_columns(coordinates, items, torques):
        seen[c] = seen.get(c, 0) + 1
    return [f"the result column '{c}' would be written {n} times: rename the joint or item whose name makes it "
            f"(a joint 'a' writes 'a', 'a_dot', 'a_ddot'; an item 'e' writes 'e.Fx', ...)"
            for c, n in seen.items() if n > 1]
