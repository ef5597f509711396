"""Short runs of the built-in cases shared by the results tests (each simulated once per session)."""

from __future__ import annotations

import functools

from equipoise.cases import get_case
from equipoise.simulation.run import simulate


@functools.lru_cache(maxsize=None)
def short_run(case: str, method: str = "reference", t_end: float = 0.5, dt: float = 1e-3, variant=None):
    c = get_case(case, variant)
    traj = simulate(c.system, c.x0, t_end=t_end, dt=dt, method=method)
    traj.meta["target"] = {"label": case, "case": case, "variant": variant}
    return c, traj
