"""The one place where every mode checks its initial state and actuator input.

``simulate``, ``cosimulate``, ``simulate_batch``, the driven solves and the
co-simulation master all call these, so a bad ``x0`` or ``tau`` gets the same
:class:`~equipoise.errors.InputError` (a ``ValueError``) whichever mode is run.
"""

from __future__ import annotations

import numpy as np

from equipoise.errors import InputError


def check_state(x0, size: int, *, what: str = "x0", alternatives: str = "") -> np.ndarray:
    """``x0`` as ``size`` finite floats, else an :class:`InputError` naming ``what`` and the expected size."""
    try:
        x = np.asarray(x0, float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be {size} numbers{alternatives}, got {x0!r}") from None
    if x.size != size:
        raise InputError(f"{what} has {x.size} entries; it must have {size}{alternatives}")
    if not np.all(np.isfinite(x)):
        bad = int(np.argmax(~np.isfinite(x)))
        raise InputError(f"{what}[{bad}] = {x[bad]}: the initial state must be finite")
    return x


def check_tau(tau, m: int) -> np.ndarray:
    """The constant actuator input: zeros when ``tau`` is None, else ``m`` finite numbers (one per body coordinate)."""
    if tau is None:
        return np.zeros(m)
    try:
        t = np.asarray(tau, float).reshape(-1)
    except (TypeError, ValueError):
        t = None
    if t is None or t.size != m or not np.all(np.isfinite(t)):
        shown = t.tolist() if t is not None else repr(tau)
        raise InputError(f"tau must be {m} finite number{'s' if m != 1 else ''} (one per primary coordinate), "
                         f"got {shown}")
    return t
