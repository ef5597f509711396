"""A design study: what a design file (:mod:`.spec`) asks, solved stage by stage.

1. the prediction at the nominal design (:func:`~equipoise.prediction.solve.predict`, with the file's starts);
2. the sensitivities of its optimum to ``parameters`` (:mod:`.sensitivity`);
3. the co-design over ``codesign``'s bounds (:mod:`.codesign`);
4. the front (:mod:`.pareto`), co-designing the same parameters at each point.

A failed stage after the first is recorded (its status in :attr:`DesignStudy.solves`) and the others
go on; a failed nominal prediction raises.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from equipoise.errors import SensitivityError, SolverFailedError
from equipoise.prediction.solve import predict
from equipoise.design.api import DesignSensitivity, design_sensitivities
from equipoise.design.codesign import CodesignResult, codesign
from equipoise.design.pareto import ParetoFront, pareto_front
from equipoise.design.spec import DesignSpec


@dataclass(frozen=True, eq=False)
class DesignStudy:
    """Every result of a design study, and one record per solve (``stage``, ``status``, ...)."""

    spec: DesignSpec
    prediction: object
    sensitivity: DesignSensitivity | None
    codesign: CodesignResult | None
    front: ParetoFront | None
    solves: list[dict] = field(default_factory=list)
    wall_time_s: float = 0.0

    @property
    def status(self) -> str:
        return "success" if all(s["status"] in ("success", "acceptable") for s in self.solves) else "partial"


def _failed(stage: str, exc: Exception) -> dict:
    return {"stage": stage, "status": "failed", "return_status": getattr(exc, "return_status", type(exc).__name__),
            "message": str(exc)}


def run_design(spec: DesignSpec) -> DesignStudy:
    """Run every stage of ``spec`` (see the module docstring)."""
    t0 = time.perf_counter()
    ps = spec.prediction
    problem, tr, opts = ps.problem, ps.transcription, ps.solver
    start = predict(problem, transcription=tr, coupling=ps.coupling, starts=ps.starts, seed=ps.seed, solver=opts)
    solves = [{"stage": "prediction", "status": start.status, "return_status": start.return_status,
               "objective": start.objective, "iterations": start.iterations, "wall_time_s": start.wall_time_s}]
    sens = cd = front = None
    if spec.parameters:
        try:
            sens = design_sensitivities(problem, spec.parameters, transcription=tr, solver=opts, start=start)
            solves.append({"stage": "sensitivities (fixed-design polish)", **sens.solve.to_dict(),
                           "kkt_size": sens.raw.kkt_size, "kkt_cpu_time_s": sens.raw.cpu_time_s,
                           "strict_active_set": sens.raw.active.strict})
        except (SolverFailedError, SensitivityError) as exc:
            solves.append(_failed("sensitivities", exc))
    if spec.codesign:
        try:
            cd = codesign(problem, spec.codesign, transcription=tr, solver=opts, start=start)
            solves.append({"stage": "co-design (fixed-design start)", **cd.start.to_dict()})
            solves.append({"stage": "co-design", **cd.solution.to_dict()})
        except SolverFailedError as exc:
            solves.append(_failed("co-design", exc))
    if spec.front is not None:
        f = spec.front
        try:
            front = pareto_front(problem, f.second, points=f.points, fraction=f.fraction, values=f.values,
                                 bounds=spec.codesign or None, transcription=tr, solver=opts, start=start)
            for p in front.points:
                solves.append({"stage": f"front ({f.second} <= {p.epsilon:.6g})" if f.second.startswith("peak:")
                               else f"front ({f.second} = {p.epsilon:.6g})", "status": p.status,
                               "return_status": p.return_status, "objective": p.objective,
                               "iterations": p.iterations, "cpu_time_s": p.cpu_time_s})
            for eps, status in front.failures:
                solves.append({"stage": f"front (epsilon {eps:.6g})", "status": "failed", "return_status": status})
        except SolverFailedError as exc:
            solves.append(_failed("front", exc))
    return DesignStudy(spec, start, sens, cd, front, solves, time.perf_counter() - t0)
