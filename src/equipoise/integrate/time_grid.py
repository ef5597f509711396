"""The uniform output grid every mode samples its results on."""

from __future__ import annotations

import numpy as np

MAX_SAMPLES = 10**8
"""The most samples a grid may have: a trajectory of 10⁸ samples already takes gigabytes."""


def time_grid(t_end: float, dt: float) -> np.ndarray:
    """Uniform grid ``0, dt, 2 dt, ..., t_end``; ``t_end`` must be a multiple of ``dt``."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be finite and > 0, got {t_end}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be finite and > 0, got {dt}")
    if t_end / dt >= MAX_SAMPLES:
        raise ValueError(f"t_end / dt = {t_end / dt:.3g} samples, more than {MAX_SAMPLES:.0e}: raise dt")
    n = int(round(t_end / dt))
    if n < 1 or abs(n * dt - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end = {t_end} is not a whole multiple of dt = {dt}")
    return dt * np.arange(n + 1)
