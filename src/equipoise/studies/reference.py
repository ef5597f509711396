"""The monolithic reference of every study, and its error floor.

A study compares a method with the monolithic system integrated by CVODES at
tight tolerances, sampled on the method's own grid.  Where the method's error
comes down to the reference's own, the error measures the reference: a fit of
the order through such points bends (RK4's "order 3.06" over 0.01, 0.001,
0.0001 s when its last error is 1.5e-12 rad).  :func:`error_floor` estimates
that floor per quantity as the largest difference between the reference and a
second one at ``FLOOR_LOOSENING`` times its tolerances, which is about that
factor times the reference's own error, and never below round-off; the order
fits leave out the steps whose error is at or below it
(:func:`equipoise.results.compare.fit_orders`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from equipoise.results.trajectory import Trajectory
from equipoise.simulation.run import simulate
from equipoise.system.assembly import System

FLOOR_LOOSENING = 10.0
# the floor is never below round-off: this many ulps of max(1, |quantity|) (a reference at rest, as the
# vertical case's θ, differs from its loosened copy by round-off alone, which is no floor)
ROUNDOFF_ULPS = 100.0


def reference_runs(system: System, x0, *, t_end: float, dts: Sequence[float], rtol: float, atol: float,
                   functions=None) -> dict[float, Trajectory]:
    """The reference sampled every ``dt``, for each step."""
    return {dt: simulate(system, x0, t_end=t_end, dt=dt, rtol=rtol, atol=atol, functions=functions) for dt in dts}


def error_floor(system: System, x0, reference: Trajectory, quantities: Sequence[str], *, t_end: float, dt: float,
                rtol: float, atol: float, functions=None) -> dict[str, float]:
    """Per quantity, max |reference − the reference at ``FLOOR_LOOSENING`` × (rtol, atol)| on its grid,
    and at least ``ROUNDOFF_ULPS`` · eps · max(1, max |reference|).

    Measured on the horizontal two-link case over 3 s at rtol 1e-14: 1.1e-11 rad in θ1, 2.7e-13 m in r.
    """
    loose = simulate(system, x0, t_end=t_end, dt=dt, rtol=FLOOR_LOOSENING * rtol, atol=FLOOR_LOOSENING * atol,
                     functions=functions)
    if loose.time.shape != reference.time.shape:
        raise ValueError("the loosened reference does not share the reference's grid")
    eps = np.finfo(float).eps
    return {q: max(float(np.max(np.abs(loose[q] - reference[q]))),
                   ROUNDOFF_ULPS * eps * max(1.0, float(np.max(np.abs(reference[q]))))) for q in quantities}
