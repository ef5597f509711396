"""What a prediction returns, and the typed errors it raises.

:class:`PredictionResult` holds the status, IPOPT's return status, the
objective (and each weighted term), the constraint violation, iteration
counts (NLP, summed over coupling iterations, and coupling), wall times,
the staggered residual history, the other starts of a multi-start, and the
trajectory on a fine grid as a :class:`~equipoise.results.Trajectory`
(``trajectory.csv`` columns plus ``tau_<joint>``).  The raw decision vector
and multipliers are kept for warm starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from equipoise.results.trajectory import Trajectory
from equipoise.errors import CouplingDivergedError, CouplingError, CouplingStalledError, PredictionError, SolverFailedError


@dataclass(frozen=True)
class StartReport:
    """One start of a multi-start solve."""

    index: int
    status: str
    return_status: str
    objective: float
    iterations: int
    wall_time_s: float
    best: bool = False
    label: str = ""

    def to_dict(self) -> dict:
        return {"index": self.index, "label": self.label, "status": self.status, "return_status": self.return_status,
                "objective": self.objective, "iterations": self.iterations, "wall_time_s": self.wall_time_s,
                "best": self.best}


@dataclass(eq=False)
class PredictionResult:
    """A solved prediction (see the module docstring)."""

    status: str
    return_status: str
    objective: float
    objective_terms: dict[str, float]
    constraint_violation: float
    iterations: int
    coupling_iterations: int
    wall_time_s: float
    build_time_s: float
    trajectory: Trajectory
    transcription: str
    coupling: str
    layout: str
    w: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    residual_history: list[float] = field(default_factory=list)
    omega_history: list[float] = field(default_factory=list)
    starts: list[StartReport] = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    minima: list = field(default_factory=list)  # LocalMinimum, best first: distinct minima on this grid
    exploration: dict | None = None  # the coarse-grid starts and minima (see equipoise.prediction.explore)

    def timing(self) -> dict:
        """Where the kept solve's time went: IPOPT's function evaluations (wall and CPU, per function)
        against the whole NLP solve; the rest is IPOPT itself, chiefly the KKT factorisations."""
        st = self.stats
        wall = {k[len("t_wall_nlp_"):]: v for k, v in st.items() if k.startswith("t_wall_nlp_")}
        cpu = {k[len("t_proc_nlp_"):]: v for k, v in st.items() if k.startswith("t_proc_nlp_")}
        total = st.get("nlp_solve_wall_time_s", float("nan"))
        ev = float(sum(wall.values()))
        return {"nlp_solve_wall_s": total, "evaluations_wall_s": ev, "evaluations_cpu_s": float(sum(cpu.values())),
                "evaluations_fraction": ev / total if total and total > 0 else float("nan"),
                "evaluations_wall_s_by_function": wall}

    def summary(self) -> dict:
        """The JSON-ready statistics (``summary.json``)."""
        return {
            "status": self.status, "return_status": self.return_status, "objective": self.objective,
            "objective_terms": dict(self.objective_terms), "constraint_violation": self.constraint_violation,
            "iterations": self.iterations, "coupling_iterations": self.coupling_iterations,
            "wall_time_s": self.wall_time_s, "build_time_s": self.build_time_s,
            "transcription": self.transcription, "coupling": self.coupling, "layout": self.layout,
            "residual_history": list(self.residual_history), "omega_history": list(self.omega_history),
            "starts": [s.to_dict() for s in self.starts],
            "timing": self.timing(),
            "local_minima": [m.to_dict() for m in self.minima],
            "exploration": self.exploration,
        }
