"""Smoke tests of benchmarks 1 (dynamics) and 2 (rollout): quick runs, well-formed tables, agreement.

Nothing here asserts a timing: the benchmarks report speed, the tests
check that they run and that what they compare agrees.  The Pinocchio C++
loop of benchmark 1 takes one and a half to three minutes to compile, so
these tests never build it: with ``build_peer=False`` that peer runs only
when a previous ``equipoise bench dynamics`` left it in the kernel cache,
and the test of its column is skipped, saying so, otherwise.  Everything
else (equipoise's generated loops, Pinocchio from Python, MuJoCo) always
runs.
"""

import json
import math

import pytest

from equipoise.bench import dynamics, rollout
from equipoise.cli import app
from equipoise.codegen.cache import find_compiler

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler: the benchmarks measure compiled code")

# Both sides evaluate the same exact recursive algorithms (ABA, RNEA) on the same model in double
# precision; their results differ by round-off of O(N) operations (measured ~1e-15 relative for N <= 8).
DYNAMICS_REL_TOL = 1e-12


def _well_formed(table) -> dict:
    assert table.title and table.rows
    assert all(len(r) == len(table.columns) for r in table.rows), "every row fills every column"
    json.dumps(table.as_dict(), allow_nan=False)  # what `equipoise bench --out` writes (strict JSON: no NaN)
    return {c: i for i, c in enumerate(table.columns)}


def _positive(x) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0


@pytest.fixture(scope="module")
def dynamics_table():
    pytest.importorskip("pinocchio", reason="benchmark 1 compares with Pinocchio (pip install pin)")
    return dynamics.run(quick=True, build_peer=False)


def test_dynamics_quick_table_and_agreement(dynamics_table):
    t = dynamics_table
    col = _well_formed(t)
    assert len(t.rows) == 2 * len(dynamics.benchmark_models(quick=True))  # fd/aba and id/rnea per model
    for r in t.rows:
        for c in ("equipoise C loop [µs]", "CasADi from Python [µs]", "Pinocchio from Python [µs]", "C [kB]"):
            assert _positive(r[col[c]]), (r[col["model"]], c, r[col[c]])
        assert r[col["max rel. diff"]] <= DYNAMICS_REL_TOL, (r[col["model"]], r[col["call"]])
    assert any("scaling exponent of equipoise fd" in n for n in t.notes)


def test_dynamics_pinocchio_cpp_peer(dynamics_table):
    t = dynamics_table
    if any("C++ loop: skipped" in n for n in t.notes):
        pytest.skip("Pinocchio C++ loop not in the kernel cache (its build takes 1.5-3 min); "
                    "`equipoise bench dynamics` builds it once")
    col = _well_formed(t)
    for r in t.rows:
        assert _positive(r[col["Pinocchio C++ loop [µs]"]]) and _positive(r[col["ratio"]])
        # the row's diff covers the C++ loop too when it ran
        assert r[col["max rel. diff"]] <= DYNAMICS_REL_TOL


def test_rollout_quick_table_and_agreement():
    pytest.importorskip("mujoco", reason="benchmark 2 compares with MuJoCo")
    t = rollout.run(quick=True)
    col = _well_formed(t)
    thesis = [r for r in t.rows if not r[0].startswith("chain")]
    chains = [r for r in t.rows if r[0].startswith("chain")]
    assert len(thesis) >= 3  # equipoise states, simulate, mujoco.rollout (+ mj_step C loop when it builds)
    assert [r[0].split(":")[0] for r in chains] == ["chain N=2"] * 3 + ["chain N=8"] * 3
    for r in t.rows:
        assert _positive(r[col["time [ms]"]]) and _positive(r[col["wall [ms]"]])
        # the same RK4 on the same ODE: round-off and MuJoCo's 1e-15 inertia floor (measured ~1e-15 for the
        # thesis model, 4e-14 for the 8-link chain)
        assert r[col["final |Δx|∞ vs MuJoCo"]] <= 1e-11
    for r in thesis:
        # RK4 at dt = 1e-4 over 0.1 s: truncation error ~1e-12 against CVODES at 1e-12 (measured 3e-13)
        assert r[col["final |Δx|∞ vs reference"]] <= 1e-9


def test_bench_cli_writes_json(tmp_path):
    from typer.testing import CliRunner

    pytest.importorskip("mujoco", reason="benchmark 2 compares with MuJoCo")
    res = CliRunner().invoke(app, ["bench", "rollout", "--quick", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "benchmarks.json").read_text())
    assert set(data) == {"rollout"} and data["rollout"]["rows"]


def test_prediction_quick_table():
    """Benchmark 5 in quick mode: the free fall it times is recovered and the lift succeeds (no timing asserted)."""
    from equipoise.bench import run_benchmark

    t = run_benchmark("prediction", quick=True)
    _well_formed(t)  # the lift row has no reference deviation (NaN in the table): null in the JSON
    rows = {r[0]: r for r in t.rows}
    ff = rows["free fall (horizontal)"]
    assert ff[3] == "success" and ff[7] < 1e-5 and ff[8] < 1e-3
    assert rows["lift"][3] == "success"
    assert any("target" in n for n in t.notes)


def test_cosim_quick_table():
    """Benchmark 3 in quick mode: each timed scheme ran and stayed near the reference (no timing asserted)."""
    from equipoise.bench import run_benchmark

    t = run_benchmark("cosim", quick=True)
    _well_formed(t)
    rows = {r[0]: r for r in t.rows}
    err = t.columns.index("max |Δθ| [rad]")
    assert rows["implicit3-c1"][err] < 1e-6  # 0.3 s at H = 1 ms: the implicit scheme's error is ~1e-10
    assert rows["zoh-jacobi"][2] > 0


def _bench_without(module: str, *args: str):
    """``equipoise bench ARGS`` in a fresh interpreter in which ``import MODULE`` fails (as if not installed)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[1] / "src")
    code = (f"import sys; sys.modules[{module!r}] = None; sys.argv = ['equipoise', 'bench', *{list(args)!r}]; "
            "from equipoise.cli import main; main()")
    env = {**os.environ, "COLUMNS": "80", "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)


@pytest.mark.parametrize("module, bench, package", [("pinocchio", "dynamics", "pin"), ("mujoco", "rollout", "mujoco")])
def test_bench_missing_peer_is_one_line_naming_the_extra(module, bench, package):
    res = _bench_without(module, bench, "--quick")
    assert res.returncode == 2, res.stdout + res.stderr
    text = (res.stdout + res.stderr).strip()
    assert "Traceback" not in text
    assert len(text.splitlines()) == 1, text
    assert ".[bench]" in text and f"'{package}'" in text


def test_quick_dynamics_does_not_build_the_cpp_peer(monkeypatch):
    """A quick run never compiles the Pinocchio C++ loop (minutes); it is skipped with a note when not cached."""
    pytest.importorskip("pinocchio", reason="benchmark 1 compares with Pinocchio (pip install pin)")
    from equipoise.bench import pinocchio_loop

    def no_build():
        raise AssertionError("a quick run built the C++ peer")

    monkeypatch.setattr(pinocchio_loop, "cached", lambda: False)
    monkeypatch.setattr(pinocchio_loop, "build", no_build)
    t = dynamics.run(quick=True)
    assert any("C++ loop: skipped" in n for n in t.notes)
def test_fastcall_quick_table():
    """The fast single call against pinocchio.aba from Python: both ran, and they agree (no timing asserted)."""
    pytest.importorskip("pinocchio")
    from equipoise.bench import run_benchmark

    t = run_benchmark("fastcall", quick=True)
    _well_formed(t)
    diff = t.columns.index("max rel. diff")
    assert len(t.rows) == 2 and all(r[diff] < 1e-12 for r in t.rows)


def test_first_build_quick_table():
    """The first-build benchmark in quick mode: a fresh process and cache per chain, a library built in each."""
    pytest.importorskip("mujoco", reason="the first-build benchmark compares with MuJoCo")
    from equipoise.bench import first_build
    from equipoise.codegen.cache import find_compiler

    t = first_build.run(quick=True)
    col = _well_formed(t)
    assert [r[0] for r in t.rows] == ["N=2", "N=8"]
    for r in t.rows:
        assert _positive(r[col["first result CPU [s]"]]) and _positive(r[col["MuJoCo wall [s]"]])
        assert r[col["built CPU [s]"]] >= r[col["first result CPU [s]"]]
        if find_compiler() is not None:
            assert _positive(r[col["of it gcc [s]"]]) and _positive(r[col["library [kB]"]])


def test_cli_bench_peer_runs_and_is_timed(tmp_path):
    """The whole-process benchmark's peer (a fresh Python running MuJoCo on the exported MJCF) runs, saves its
    3 s of states, and its time comes back from os.wait4 (no timing asserted)."""
    import os
    import sys

    import numpy as np

    pytest.importorskip("mujoco")
    from equipoise.bench.cli_process import PEER, _timed
    from equipoise.cases import get_case
    from equipoise.export.mujoco import to_mjcf

    case = get_case("two-link-smd")
    xml = tmp_path / "m.xml"
    xml.write_text(to_mjcf(case.system.model, timestep=1e-3, integrator="RK4"))
    q0 = ",".join(repr(float(v)) for v in case.x0[:case.system.model.nq])
    wall, cpu = _timed([sys.executable, "-c", PEER, str(xml), str(tmp_path / "s.npy"), q0], dict(os.environ))
    assert wall > 0 and cpu > 0
    states = np.load(tmp_path / "s.npy")
    assert states.shape[:2] == (1, 3000) and np.all(np.isfinite(states))
    with pytest.raises(RuntimeError, match="failed"):
        _timed([sys.executable, "-c", "raise SystemExit(3)"], dict(os.environ))
