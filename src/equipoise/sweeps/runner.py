"""Run a sweep: validate, skip what is done, farm the rest out in chunks, write each result once, summarise.

The folder ``out/`` holds:

* ``runs/<key>.json``: one small file per variant, named by the hash of its
  inputs (:func:`~equipoise.sweeps.sampling.variant_key`) and written
  atomically (a hidden temporary file renamed into place), so a file that
  exists is complete; with ``keep_trajectories`` also ``trajectories/<key>.h5``;
* ``summary.parquet`` (pyarrow) and ``summary.csv``: one row per variant of
  the spec (key, status, parameters, outputs, error type and message);
* ``summary.json``: counts of variants, done, failed (each with its typed
  error), skipped (already done by an earlier run), the executor, the time;
* ``report.html`` (see :mod:`equipoise.sweeps.report`).

Running the same spec again skips every variant whose file exists and
finishes the rest: an interrupted sweep resumes.  A second writer on the
same folder is refused (a lock file), never interleaved.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from equipoise.errors import InputError
from equipoise.results.atomic import atomic_write_many
from equipoise.results.jsonable import json_default, write_json
from equipoise.sweeps.sampling import question_key, variant_key, variant_table
from equipoise.sweeps.spec import SweepSpec
from equipoise.sweeps.variants import build_base, run_chunk, with_parameters


@dataclass
class SweepResult:
    """A finished (or interrupted) sweep: ``status``, the counts, and one row per variant."""

    status: str
    out: Path
    names: list[str]
    rows: list[dict]
    counts: dict
    executor: str
    wall_time_s: float
    errors: list[dict] = field(default_factory=list)

    def column(self, name: str) -> np.ndarray:
        """A parameter or output over every variant (NaN where a variant failed)."""
        def value(r):
            if name in r["parameters"]:
                return r["parameters"][name]
            return r.get("outputs", {}).get(name, np.nan)
        return np.array([value(r) for r in self.rows], float)


def _check_against_base(spec: SweepSpec, base) -> None:
    """Every parameter and output name against the base, before any work."""
    system = base.system
    values = {}
    for name, p in spec.parameters.items():
        values[name] = (p.values or [p.range[0]])[0]
    try:
        with_parameters(system, values)
    except (KeyError, ValueError) as exc:
        raise InputError(f"sweep parameters: {exc.args[0] if exc.args else exc}") from None
    cols = set(system.coordinate_names)
    cols |= {c + s for c in system.coordinate_names for s in ("_dot", "_ddot")}
    items = {e.name for e in system.equipment}
    joints = set(system.primary.coordinate_names)
    for o in spec.outputs:
        kind, _, arg = o.partition(":")
        if kind in ("max_abs", "final", "rms") and arg not in cols and not (spec.mode == "predict" and arg.startswith("tau_")):
            raise InputError(f"output '{o}': no column '{arg}' (coordinates: {', '.join(system.coordinate_names)})")
        if kind in ("peak_force", "peak_moment") and arg not in items:
            raise InputError(f"output '{o}': no item '{arg}' (items: {', '.join(sorted(items)) or 'none'})")
        if kind in ("objective", "peak_tau") and spec.mode != "predict":
            raise InputError(f"output '{o}' needs mode predict")
        if kind == "peak_tau" and arg not in joints:
            raise InputError(f"output '{o}': no joint '{arg}' (joints: {', '.join(sorted(joints))})")
        if kind == "energy_error" and spec.mode != "simulate":
            raise InputError(f"output '{o}' is reported by mode simulate only")


@contextlib.contextmanager
def _locked(out: Path):
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / ".sweep.lock", os.O_CREAT | os.O_RDWR, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"{out}: another sweep is writing to this folder (its lock is held)") from None
        yield
    finally:
        os.close(fd)


def _done_keys(runs: Path) -> set[str]:
    """Keys of complete run files (temporary files are hidden and never counted)."""
    return {p.stem for p in runs.glob("*.json") if not p.name.startswith(".")}


def _read(runs: Path, key: str) -> dict | None:
    try:
        return json.loads((runs / f"{key}.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _write_records(out: Path, records: list[dict]) -> None:
    """One chunk's run files (and trajectories), each complete or absent, flushed to disk together."""
    for record in records:
        traj = record.pop("trajectory", None)
        if traj is not None:
            from equipoise.results.trajectory import Trajectory

            Trajectory(np.asarray(traj["time"]), {k: np.asarray(v) for k, v in traj["columns"].items()},
                       traj["units"], {"sweep_key": record["key"]}).save(out / "trajectories" / f"{record['key']}.h5")
    atomic_write_many([(out / "runs" / f"{r['key']}.json",
                        (json.dumps(r, default=json_default, allow_nan=True) + "\n").encode("utf-8")) for r in records])


def _chunks(items: list, size: int):
    for i in range(0, len(items), size):
        yield items[i:i + size]


@dataclass(frozen=True, eq=False)
class SweepPlan:
    """A checked sweep, before any work: its base, parameter names, value table and variant keys."""

    spec: SweepSpec
    root: Path
    names: list
    table: np.ndarray
    keys: list


def plan_sweep(spec: SweepSpec, *, root: str | Path = ".") -> SweepPlan:
    """Build the base and check every name, value and key of ``spec`` (raises :class:`InputError`), no work."""
    root = Path(root).resolve()
    base = build_base(spec, root)
    _check_against_base(spec, base)
    names, table = variant_table(spec)
    question = question_key(spec, base.fingerprint)
    keys = [variant_key(question, dict(zip(names, row))) for row in table]
    if len(set(keys)) != len(keys):
        raise InputError("the sweep lists the same variant twice (equal parameter values)")
    return SweepPlan(spec, root, names, table, keys)


def run_sweep(spec: SweepSpec, *, out: str | Path, root: str | Path = ".", executor=None,
              progress=None, report: bool = True, plan: SweepPlan | None = None) -> SweepResult:
    """Run ``spec`` into ``out`` on ``executor`` (default: :class:`~.executors.LocalProcesses`).

    ``root`` is the folder the spec's file names are relative to;
    ``progress(done, total)`` is called as chunks finish; ``plan`` is
    :func:`plan_sweep`'s (made here when not given).  Raises
    :class:`~equipoise.errors.InputError` before any work for a spec that does
    not fit its base; a failing variant is recorded, never raised.
    """
    out = Path(out)
    plan = plan or plan_sweep(spec, root=root)
    root, names, table, keys = plan.root, plan.names, plan.table, plan.keys
    t0 = time.perf_counter()
    with _locked(out):
        runs = out / "runs"
        runs.mkdir(exist_ok=True)
        done_before = _done_keys(runs) & set(keys)
        pending = [(k, row) for k, row in zip(keys, table) if k not in done_before]
        own = executor is None and pending
        if own:
            from equipoise.sweeps.executors import LocalProcesses

            executor = LocalProcesses(min(os.cpu_count() or 1, max(1, -(-len(pending) // spec.batch))))
        label = executor.description if executor is not None else "none (nothing to run)"
        status, finished = "success", len(done_before)
        if progress:
            progress(finished, len(keys))
        try:
            futures = [executor.submit(run_chunk, spec.model_dump(mode="json"), str(root), names,
                                       [list(map(float, r)) for _, r in chunk], [k for k, _ in chunk])
                       for chunk in _chunks(pending, spec.batch)] if pending else []
            for fut in (executor.as_completed(futures) if futures else ()):
                records = fut.result()
                _write_records(out, records)
                finished += len(records)
                if progress:
                    progress(finished, len(keys))
        except KeyboardInterrupt:
            status = "interrupted"
            raise
        finally:
            if own:
                executor.shutdown(cancel=status != "success")
            result = _summarise(spec, out, names, keys, done_before, label, time.perf_counter() - t0,
                                status=status)
        if report:
            from equipoise.sweeps.report import write_sweep_report

            write_sweep_report(result, spec)
        return result


def _summarise(spec, out: Path, names, keys, done_before, executor: str, wall: float, *, status: str) -> SweepResult:
    runs = out / "runs"
    rows, errors, missing = [], [], 0
    for k in keys:
        rec = _read(runs, k)
        if rec is None:
            missing += 1
            continue
        rows.append(rec)
        if rec["status"] == "failed":
            errors.append({"key": k, "parameters": rec["parameters"], "error_type": rec.get("error_type"),
                           "error": rec.get("error"), "where": rec.get("where")})
    done = sum(r["status"] != "failed" for r in rows)
    counts = {"variants": len(keys), "done": done, "failed": len(errors), "skipped": len(done_before),
              "missing": missing}
    if status == "success" and missing:
        status = "incomplete"
    result = SweepResult(status, out, names, rows, counts, executor, wall, errors)
    _write_tables(result, spec)
    write_json(out / "summary.json", {
        "status": status, "name": spec.name, "mode": spec.mode, "sampling": spec.sampling, "counts": counts,
        "executor": executor, "wall_time_s": wall, "parameters": names, "outputs": list(spec.outputs),
        "failures": errors, "spec": spec.model_dump(mode="json")})
    return result


def _write_tables(result: SweepResult, spec: SweepSpec) -> None:
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    cols: dict[str, list] = {"key": [], "status": []}
    for n in result.names:
        cols[n] = []
    for o in spec.outputs:
        cols[o] = []
    cols["error_type"], cols["error"] = [], []
    for r in result.rows:
        cols["key"].append(r["key"])
        cols["status"].append(r["status"])
        for n in result.names:
            cols[n].append(float(r["parameters"][n]))
        for o in spec.outputs:
            v = r.get("outputs", {}).get(o)
            cols[o].append(None if v is None or not np.isfinite(v) else float(v))
        cols["error_type"].append(r.get("error_type"))
        cols["error"].append(r.get("error"))
    table = pa.table(cols)
    tmp = result.out / ".summary.tmp.parquet"
    pq.write_table(table, tmp)
    os.replace(tmp, result.out / "summary.parquet")
    tmp = result.out / ".summary.tmp.csv"
    pacsv.write_csv(table, tmp)
    os.replace(tmp, result.out / "summary.csv")
