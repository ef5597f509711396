"""What one worker does: build the base once, then run its variants and reduce each to the spec's outputs.

A task is plain data (the spec as a dict, the folder its file names are
relative to, the parameter names and a chunk of value rows with their keys),
so it pickles for any executor; a compiled library never travels (a
``ctypes`` handle cannot be pickled): each worker process builds or loads
its kernels from the cache once (:data:`_BASES`, :data:`_RUNS`) and reuses
them for every chunk it is given.

Fast path: a fixed-step ``simulate`` or a ``cosimulate`` sweep over
parameters the batch machinery can make symbolic (equipment masses,
stiffnesses, dampings), with outputs read from the states, runs every variant
of a chunk through one compiled step (:func:`equipoise.simulation.batch.parametric_ode`;
for co-simulation :class:`equipoise.coupling.variants.CosimVariants`, the same
checks as ``cosimulate``).  Every other variant rebuilds its system and calls the public mode.
"""

from __future__ import annotations

import hashlib
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from equipoise.sweeps.spec import SweepSpec

_BASES: dict = {}
_RUNS: dict = {}


@dataclass(frozen=True, eq=False)
class Base:
    """The base of a sweep: a system and its initial state, or a prediction problem."""

    system: object
    x0: np.ndarray | None
    t_end: float
    dt: float | None
    problem: object = None
    fingerprint: str = ""


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def build_base(spec: SweepSpec, root: Path) -> Base:
    """The base system (or problem) of ``spec``, its files read relative to ``root``."""
    b = spec.base
    if b.case is not None:
        from equipoise.cases.builtin import get_case

        c = get_case(b.case, b.variant)
        return Base(c.system, np.asarray(c.x0, float), c.t_end, None, fingerprint=f"case:{b.case}:{b.variant}")
    if b.scenario is not None:
        from equipoise.scenario.loader import load_scenario

        path = (root / b.scenario).resolve()
        sc = load_scenario(path)
        return Base(sc.system, np.asarray(sc.x0, float), sc.t_end, sc.dt, fingerprint=f"scenario:{_file_digest(path)}")
    if b.task is not None:
        from equipoise.prediction.tasks import lift_problem, thesis_free_fall

        problem = lift_problem() if b.task == "lift" else thesis_free_fall(b.variant or "horizontal")[0]
        return Base(problem.system, None, problem.horizon, None, problem=problem,
                    fingerprint=f"task:{b.task}:{b.variant}")
    from equipoise.prediction.spec import load_prediction

    path = (root / b.problem).resolve()
    ps = load_prediction(path)
    return Base(ps.problem.system, None, ps.problem.horizon, None, problem=ps.problem,
                fingerprint=f"problem:{_file_digest(path)}")


def with_parameters(system, values: dict[str, float]):
    """``system`` rebuilt with each ``<item>.<parameter>`` set to its value (the body is not touched)."""
    from equipoise.system.assembly import assemble

    by_item: dict[str, dict] = {}
    for name, v in values.items():
        item, _, par = name.partition(".")
        by_item.setdefault(item, {})[par] = float(v)
    items = []
    for e in system.equipment:
        changes = by_item.pop(e.name, None)
        if changes:
            kw = e.parameters()
            unknown = sorted(set(changes) - set(kw))
            if unknown:
                raise KeyError(f"'{e.name}' ({e.kind}) has no parameter {unknown[0]}; it has {', '.join(kw)}")
            e = type(e)(e.name, e.site, **{**kw, **changes})
        items.append(e)
    if by_item:
        raise KeyError(f"no equipment '{next(iter(by_item))}'; the items are "
                       f"{', '.join(e.name for e in system.equipment) or 'none'}")
    return assemble(system.primary, items)


def _columns_needed(spec: SweepSpec) -> set[str]:
    out = set()
    for o in spec.outputs:
        kind, _, arg = o.partition(":")
        if kind in ("max_abs", "final", "rms"):
            out.add(arg)
    return out


def _fast_path(spec: SweepSpec, base: Base) -> bool:
    """Whether every variant can run through one parametric compiled step (see the module docstring)."""
    if spec.mode not in ("simulate", "cosimulate") or spec.keep_trajectories:
        return False
    if spec.options.get("method", "rk4") == "reference":
        return False
    if any(o.partition(":")[0] not in ("max_abs", "final", "rms") for o in spec.outputs):
        return False
    states = set(base.system.coordinate_names) | {c + "_dot" for c in base.system.coordinate_names}
    if not _columns_needed(spec) <= states:
        return False
    items = {e.name: e for e in base.system.equipment}
    for name in spec.parameters:
        item, _, par = name.partition(".")
        if item not in items or par not in items[item].parameter_paths():
            return False
    return True


def reduce_outputs(spec: SweepSpec, traj, *, result=None) -> dict[str, float]:
    """The spec's outputs of one run (a Trajectory, and a PredictionResult for predictions)."""
    out = {}
    for o in spec.outputs:
        kind, _, arg = o.partition(":")
        if kind == "objective":
            out[o] = float(result.objective)
        elif kind == "energy_error":
            out[o] = float(traj.meta.get("energy", {}).get("max_rel_balance_error", np.nan))
        elif kind == "peak_tau":
            out[o] = float(np.max(np.abs(traj[f"tau_{arg}"])))
        elif kind in ("peak_force", "peak_moment"):
            comps = ("Fx", "Fy", "Fz") if kind == "peak_force" else ("Mx", "My", "Mz")
            out[o] = float(np.max(np.sqrt(sum(traj[f"{arg}.{c}"] ** 2 for c in comps))))
        else:
            col = traj[arg]
            out[o] = float({"max_abs": lambda: np.max(np.abs(col)), "final": lambda: col[-1],
                            "rms": lambda: np.sqrt(np.mean(col ** 2))}[kind]())
    return out


def _failed(key: str, values: dict, exc: BaseException) -> dict:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return {"key": key, "status": "failed", "parameters": values, "outputs": {},
            "error_type": type(exc).__name__, "error": str(exc).strip().splitlines()[0][:500] if str(exc) else "",
            "where": where}


def _run_fast(spec: SweepSpec, base: Base, names, rows, keys) -> list[dict]:
    from equipoise.codegen.fastrun import make_run
    from equipoise.integrate.steppers import rk_step_function
    from equipoise.integrate.tableau import resolve_tableau
    from equipoise.integrate.time_grid import time_grid
    from equipoise.simulation.batch import _variant_table, parametric_ode

    method = str(spec.options.get("method", "rk4"))
    t_end, dt = float(spec.options.get("t_end", base.t_end)), float(spec.options.get("dt", base.dt or 1e-3))
    t = time_grid(t_end, dt)
    if spec.mode == "cosimulate":
        from equipoise.coupling.variants import CosimVariants

        scheme = str(spec.options.get("scheme", "implicit"))
        cache_key = (id(base), tuple(names), method, scheme)
        if cache_key not in _RUNS:
            _RUNS[cache_key] = CosimVariants.of(base.system, names, scheme=scheme, primary=method, equipment=method)
        runner = _RUNS[cache_key]

        def states(row):
            return runner.run(base.x0, row, t_end=t_end, dt=dt, where="sweep variant")
    else:
        cache_key = (id(base), tuple(names), method)
        if cache_key not in _RUNS:
            _RUNS[cache_key] = make_run(rk_step_function(parametric_ode(base.system, names), resolve_tableau(method)))
        run, m = _RUNS[cache_key], base.system.primary.nq

        def states(row):
            return np.column_stack([base.x0, run(base.x0, np.r_[np.zeros(m), row], dt, t.size - 1,
                                                 where="sweep variant")])
    sysm = base.system
    cols = {c: i for i, c in enumerate(sysm.coordinate_names)}
    cols.update({c + "_dot": sysm.nq + i for i, c in enumerate(sysm.coordinate_names)})
    records = []
    for row, key in zip(rows, keys):
        values = dict(zip(names, map(float, row)))
        t0 = time.perf_counter()
        try:
            _variant_table(sysm, {n: [v] for n, v in values.items()})  # the item's own checks (mass > 0, ...)
            traj = _StateColumns(states(row), cols)
            records.append({"key": key, "status": "success", "parameters": values,
                            "outputs": reduce_outputs(spec, traj), "wall_time_s": time.perf_counter() - t0})
        except Exception as exc:  # recorded with its type: one variant never stops the others
            records.append(_failed(key, values, exc))
    return records


class _StateColumns:
    """The ``c``/``c_dot`` columns of a state history, read like a Trajectory's."""

    def __init__(self, X, index):
        self.X, self.index, self.meta = X, index, {}

    def __getitem__(self, name):
        return self.X[self.index[name]]


def _run_one(spec: SweepSpec, base: Base, values: dict, key: str, guess=None):
    """One variant through the public mode: ``(record, trajectory, result)``."""
    from equipoise.coupling.master import cosimulate
    from equipoise.prediction.solve import predict
    from equipoise.simulation.run import simulate

    t0 = time.perf_counter()
    system = with_parameters(base.system, values)
    opts = spec.options
    result = None
    if spec.mode == "predict":
        problem = replace(base.problem, system=system)
        kw = {}
        if "intervals" in opts:
            from equipoise.prediction.collocation import HermiteSimpson

            kw["transcription"] = HermiteSimpson(intervals=int(opts["intervals"]))
        result = predict(problem, guess=guess, **kw) if guess is not None else predict(problem, **kw)
        traj, status = result.trajectory, result.status
    else:
        t_end, dt = float(opts.get("t_end", base.t_end)), float(opts.get("dt", base.dt or 1e-3))
        if spec.mode == "simulate":
            # compile=False: a rebuilt variant's constants differ, so generated C would cost a compiler
            # run per variant; the VM is faster for one run
            traj = simulate(system, base.x0, t_end=t_end, dt=dt, method=opts.get("method", "rk4"),
                               compile=False)
        else:
            traj = cosimulate(system, base.x0, t_end=t_end, dt=dt, scheme=str(opts.get("scheme", "implicit")),
                                 primary=opts.get("method", "rk4"), equipment=opts.get("method", "rk4"),
                                 compile=False).trajectory
        status = traj.status
    record = {"key": key, "status": status, "parameters": values,
              "outputs": reduce_outputs(spec, traj, result=result), "wall_time_s": time.perf_counter() - t0}
    return record, traj, result


def run_chunk(spec_doc: dict, root: str, names: list[str], rows: list[list[float]], keys: list[str]) -> list[dict]:
    """Run one chunk of variants (in a worker process); returns one record per variant, failures included.

    A record is ``{key, status, parameters, outputs, wall_time_s}``, or for a
    failed variant ``{key, status: "failed", parameters, error_type, error, where}``;
    with ``keep_trajectories`` it also holds ``trajectory`` (columns as lists).
    """
    spec = SweepSpec.model_validate(spec_doc)
    bkey = (spec.base.model_dump_json(), root)
    if bkey not in _BASES:
        _BASES[bkey] = build_base(spec, Path(root))
    base = _BASES[bkey]
    rows = np.asarray(rows, float).reshape(len(keys), len(names))
    if _fast_path(spec, base):
        return _run_fast(spec, base, names, rows, keys)
    records, guess = [], None
    for row, key in zip(rows, keys):
        values = dict(zip(names, map(float, row)))
        try:
            record, traj, result = _run_one(spec, base, values, key, guess=guess)
            if spec.mode == "predict" and result.status == "success":
                guess = traj  # warm-start the next (neighbouring) variant of the chunk
            if spec.keep_trajectories:
                record["trajectory"] = {"time": traj.time.tolist(),
                                        "columns": {k: v.tolist() for k, v in traj.columns.items()},
                                        "units": dict(traj.units)}
            records.append(record)
        except Exception as exc:  # recorded with its type: one variant never stops the others
            records.append(_failed(key, values, exc))
    return records
