"""Sweeps: specs, sampling, results equal to the modes called directly, resume, failures, Dask faults, the CLI."""

import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import equipoise as eq
from equipoise.errors import InputError
from equipoise.sweeps import LocalProcesses, run_sweep, spec_from_dict
from equipoise.sweeps.sampling import variant_table
from equipoise.sweeps.variants import run_chunk, with_parameters

ROOT = Path(__file__).resolve().parents[2]
BASE = {"case": "two-link-smd", "variant": "horizontal"}


def _spec(**over):
    doc = {"name": "t", "base": BASE, "mode": "simulate", "options": {"t_end": 0.5, "dt": 1e-3, "method": "rk4"},
           "parameters": {"smd.k": {"values": [500.0, 1000.0, 2000.0]}, "smd.c": {"values": [10.0, 30.0]}},
           "outputs": ["max_abs:smd.r", "final:theta1"], "batch": 4}
    doc.update(over)
    return spec_from_dict(doc)


@pytest.mark.parametrize("over, message", [
    ({"outputs": ["max:smd.r"]}, "unknown output"),
    ({"outputs": ["peak_force"]}, "largest"),
    ({"parameters": {"k": {"values": [1.0]}}}, "<item>.<parameter>"),
    ({"parameters": {"smd.k": {"range": [2.0, 1.0], "count": 3}}}, "low < high"),
    ({"sampling": "lhs", "count": 8}, "needs a range"),
    ({"sampling": "table", "parameters": {"smd.k": {"values": [1.0, 2.0]}, "smd.c": {"values": [1.0]}}}, "equal length"),
    ({"mode": "predict"}, "needs base"),
    ({"options": {"scheme": "zoh"}}, "do not apply"),
])
def test_bad_specs_are_one_input_error(over, message):
    with pytest.raises(InputError, match=message):
        _spec(**over)


def test_names_are_checked_against_the_base_before_any_work(tmp_path):
    for over, message in (({"parameters": {"pack.mass": {"values": [1.0]}}}, "no equipment 'pack'"),
                          ({"parameters": {"smd.stiffness": {"values": [1.0]}}}, "no parameter stiffness"),
                          ({"outputs": ["max_abs:smd.q"]}, "no column 'smd.q'"),
                          ({"outputs": ["peak_force:arm"]}, "no item 'arm'")):
        with pytest.raises(InputError, match=message):
            run_sweep(_spec(**over), out=tmp_path / "x")
        assert not (tmp_path / "x" / "runs").exists()


def test_sampling_grid_table_random_and_latin_hypercube():
    names, t = variant_table(_spec())
    assert names == ["smd.k", "smd.c"] and t.shape == (6, 2)
    assert {tuple(r) for r in t} == {(k, c) for k in (500.0, 1000.0, 2000.0) for c in (10.0, 30.0)}
    rng = {"smd.k": {"range": [100.0, 1e4], "scale": "log"}, "smd.c": {"range": [0.0, 50.0]}}
    _, lhs = variant_table(_spec(sampling="lhs", count=20, parameters=rng, seed=3))
    # one sample in each of the 20 strata of every parameter (log strata for the log range)
    u = np.column_stack([np.log(lhs[:, 0] / 100.0) / np.log(100.0), lhs[:, 1] / 50.0])
    assert all(sorted(np.floor(u[:, j] * 20).astype(int)) == list(range(20)) for j in range(2))
    _, again = variant_table(_spec(sampling="lhs", count=20, parameters=rng, seed=3))
    assert np.array_equal(lhs, again)  # seeded
    _, rnd = variant_table(_spec(sampling="random", count=50, parameters=rng))
    assert np.all((rnd[:, 0] >= 100.0) & (rnd[:, 0] <= 1e4) & (rnd[:, 1] >= 0.0) & (rnd[:, 1] <= 50.0))


def test_with_parameters_changes_only_what_is_named():
    c = eq.get_case("two-link-smd")
    s = with_parameters(c.system, {"smd.k": 1234.0})
    e0, e1 = c.system.equipment[0], s.equipment[0]
    assert e1.k == 1234.0 and (e1.mass, e1.c, e1.r0) == (e0.mass, e0.c, e0.r0) and s.primary is c.system.primary
    assert with_parameters(c.system, {}).equipment[0].parameters() == e0.parameters()


def test_simulate_sweep_equals_simulate_called_directly(tmp_path):
    """The compiled fast path (one parametric step for every variant) against eq.simulate on each rebuilt system."""
    spec = _spec()
    res = run_sweep(spec, out=tmp_path / "s", executor=LocalProcesses(1), report=False)
    assert res.status == "success" and res.counts == {"variants": 6, "done": 6, "failed": 0, "skipped": 0,
                                                      "missing": 0}
    c = eq.get_case("two-link-smd", "horizontal")
    for r in res.rows:
        tr = eq.simulate(with_parameters(c.system, r["parameters"]), c.x0, t_end=0.5, dt=1e-3, method="rk4")
        assert r["outputs"]["max_abs:smd.r"] == pytest.approx(np.abs(tr["smd.r"]).max(), rel=1e-12)
        assert r["outputs"]["final:theta1"] == pytest.approx(tr["theta1"][-1], rel=1e-12)
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "s" / "summary.parquet")
    assert table.num_rows == 6 and set(table.column_names) >= {"key", "status", "smd.k", "max_abs:smd.r"}
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["counts"]["done"] == 6 and summary["failures"] == []


def test_cosimulate_chunk_equals_cosimulate_and_failures_are_recorded():
    """A diverging variant (explicit coupling of a stiff spring) is recorded with its typed error; the rest run."""
    spec = _spec(mode="cosimulate", options={"t_end": 0.2, "dt": 2e-3, "scheme": "zoh"},
                 parameters={"smd.k": {"values": [1000.0, 1e7]}}, outputs=["max_abs:smd.r", "peak_force:smd"])
    recs = run_chunk(spec.model_dump(mode="json"), str(ROOT), ["smd.k"], [[1000.0], [1e7]], ["a", "b"])
    ok, bad = recs
    c = eq.get_case("two-link-smd", "horizontal")
    tr = eq.cosimulate(with_parameters(c.system, {"smd.k": 1000.0}), c.x0, t_end=0.2, dt=2e-3,
                       scheme="zoh").trajectory
    assert ok["status"] == "success"
    assert ok["outputs"]["max_abs:smd.r"] == pytest.approx(np.abs(tr["smd.r"]).max(), rel=1e-12)
    F = np.sqrt(tr["smd.Fx"] ** 2 + tr["smd.Fy"] ** 2 + tr["smd.Fz"] ** 2)
    assert ok["outputs"]["peak_force:smd"] == pytest.approx(F.max(), rel=1e-12)
    assert bad["status"] == "failed" and bad["error_type"] == "CouplingDivergedError" and bad["error"]


def test_cosimulate_fast_path_equals_cosimulate_and_records_failures():
    """State-only outputs: every variant through one compiled co-simulation loop, failures typed as cosimulate's."""
    from equipoise.coupling.variants import CosimVariants
    from equipoise.sweeps import variants as V

    spec = _spec(mode="cosimulate", options={"t_end": 0.2, "dt": 2e-3, "scheme": "zoh"},
                 parameters={"smd.k": {"values": [1000.0, 1e7, 300.0]}}, outputs=["max_abs:smd.r", "final:theta1"])
    recs = run_chunk(spec.model_dump(mode="json"), str(ROOT), ["smd.k"], [[1000.0], [1e7], [300.0]], ["a", "b", "c"])
    assert any(isinstance(r, CosimVariants) for r in V._RUNS.values())
    c = eq.get_case("two-link-smd", "horizontal")
    for rec, k in zip(recs, (1000.0, None, 300.0)):
        if k is None:
            assert rec["status"] == "failed" and rec["error_type"] == "CouplingDivergedError"
            continue
        tr = eq.cosimulate(with_parameters(c.system, {"smd.k": k}), c.x0, t_end=0.2, dt=2e-3, scheme="zoh").trajectory
        assert rec["status"] == "success"
        assert rec["outputs"]["max_abs:smd.r"] == pytest.approx(np.abs(tr["smd.r"]).max(), rel=1e-12)
        assert rec["outputs"]["final:theta1"] == pytest.approx(tr["theta1"][-1], rel=1e-12)


def test_resume_skips_what_is_done_and_a_second_writer_is_refused(tmp_path):
    out = tmp_path / "r"
    first = run_sweep(_spec(), out=out, executor=LocalProcesses(1), report=False)
    runs = sorted((out / "runs").glob("*.json"))
    for p in runs[:2]:  # as if the sweep had been killed before these two
        p.unlink()
    (out / "runs" / ".half.tmp.json").write_text("{")  # a temporary file is never read as a result
    again = run_sweep(_spec(), out=out, executor=LocalProcesses(1), report=False)
    assert again.counts["skipped"] == 4 and again.counts["done"] == 6 and again.counts["missing"] == 0
    assert {r["key"]: r["outputs"] for r in again.rows} == {r["key"]: r["outputs"] for r in first.rows}
    fd = os.open(out / ".sweep.lock", os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with pytest.raises(InputError, match="another sweep"):
            run_sweep(_spec(), out=out, report=False)
    finally:
        os.close(fd)


def test_dask_worker_killed_mid_sweep_loses_and_duplicates_nothing(tmp_path):
    """A real LocalCluster; one worker SIGKILLed while tasks run: its tasks rerun, every variant once."""
    from equipoise.sweeps import DaskExecutor

    spec = _spec(options={"t_end": 0.3, "dt": 1e-3, "method": "reference"}, batch=1,
                 parameters={"smd.k": {"range": [500.0, 2000.0], "count": 12}})
    ex = DaskExecutor(local_workers=2)
    try:
        pids = list(ex.client.run(os.getpid).values())
        killed = []

        def progress(done, total):
            if done >= 2 and not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        res = run_sweep(spec, out=tmp_path / "d", executor=ex, progress=progress, report=False)
    finally:
        ex.shutdown()
    assert killed and res.status == "success"
    assert res.counts == {"variants": 12, "done": 12, "failed": 0, "skipped": 0, "missing": 0}
    files = [p for p in (tmp_path / "d" / "runs").iterdir() if not p.name.startswith(".")]
    assert len(files) == 12 and len({json.loads(p.read_text())["key"] for p in files}) == 12


def test_cli_sweep_killed_then_resumed(tmp_path):
    """SIGKILL of the whole sweep process group mid-run, then the same command again: it finishes the rest."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(json.dumps({
        "name": "kill", "base": BASE, "mode": "simulate", "options": {"t_end": 0.3, "dt": 1e-3, "method": "reference"},
        "parameters": {"smd.k": {"range": [500.0, 2000.0], "count": 16}}, "outputs": ["max_abs:smd.r"], "batch": 1}))
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "equipoise", "sweep", str(spec), "--out", str(out), "--workers", "1", "--no-report"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "runs").glob("[!.]*.json")) if (out / "runs").exists() else []) < 3:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = [p for p in (out / "runs").glob("*.json") if not p.name.startswith(".")]
    assert 3 <= len(done) < 16
    for p in done:
        json.loads(p.read_text())  # every file under its final name is complete
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["done"] == 16 and summary["counts"]["skipped"] >= len(done)


def test_cli_bad_spec_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nbase: {case: two-link-smd}\nmode: simulate\nparameters: {smd.k: {values: [1]}}\n"
                   "outputs: [max_abs:smd.nope]\n")
    r = subprocess.run([sys.executable, "-m", "equipoise", "sweep", str(bad), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "no column 'smd.nope'" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_the_shipped_example_spec_is_valid():
    from equipoise.sweeps import load_sweep
    from equipoise.sweeps.runner import plan_sweep

    spec, root = load_sweep(ROOT / "examples" / "sweeps" / "smd_design.yaml")
    plan = plan_sweep(spec, root=root)
    assert len(plan.keys) == 36 and len(set(plan.keys)) == 36
