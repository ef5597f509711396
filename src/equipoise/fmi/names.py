"""FMU variable names of the two boundary records (the default mapping of an FMU item).

The 24 attachment-kinematics values (:class:`~equipoise.dynamics.records.AttachmentKinematics`,
world axes; ``R_WS`` column-major as in the flat record) and the 6 wrench values
(:class:`~equipoise.dynamics.records.Wrench` on the body, about the site point).
"""

from __future__ import annotations

_AXES = ("x", "y", "z")

KIN_NAMES: tuple[str, ...] = (
    tuple(f"p_WS_{a}" for a in _AXES)
    + tuple(f"R_WS_{r}{c}" for c in (1, 2, 3) for r in (1, 2, 3))  # column-major, as the flat record
    + tuple(f"v_WS_{a}" for a in _AXES) + tuple(f"w_WS_{a}" for a in _AXES)
    + tuple(f"a_WS_{a}" for a in _AXES) + tuple(f"alpha_WS_{a}" for a in _AXES))
WRENCH_NAMES: tuple[str, ...] = tuple(f"f_W_{a}" for a in _AXES) + tuple(f"n_W_{a}" for a in _AXES)
KIN_UNITS: tuple[str, ...] = ("m",) * 3 + ("1",) * 9 + ("m/s",) * 3 + ("rad/s",) * 3 + ("m/s2",) * 3 + ("rad/s2",) * 3
WRENCH_UNITS: tuple[str, ...] = ("N",) * 3 + ("N.m",) * 3
ENERGY_NAME = "energy"              # the item's kinetic + potential + spring energy (J), absolute
DISSIPATED_NAME = "dissipated_work"  # work dissipated in its dampers since the start (J)
INPUT_DERIVATIVE_ORDERS = 3          # the schemes' input polynomials are at most cubic


def derivative_name(name: str, order: int) -> str:
    """The input carrying the ``order``-th time derivative of input ``name`` over a step."""
    return f"der{order}_{name}"
