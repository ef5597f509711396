"""Fixed-step runs with their output columns, build flags, and libraries built from two units.

The references are independent of the new paths: the states-only run and the
column loops over ``outputs``/``energy`` (the way simulate computed its columns
before), and CasADi's VM.  Same expression graphs in double precision without
contraction, so the comparisons are exact.
"""

import casadi as ca
import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.codegen import cache as codegen
from equipoise.codegen import compiler, fastrun, split
from equipoise.codegen.fastmap import make_map
from equipoise.integrate import rk_step_function
from equipoise.model.builders import planar_chain
from equipoise.simulation import run as simrun
from equipoise.system.assembly import assemble
from equipoise.system.monolithic import SystemFunctions

needs_cc = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler on this machine")

# the smallest chain whose RK4 step calls its ODE per stage (so that the step splits)
N_SPLIT = 28


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "kernels"
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(d))
    return d


def _chain(n):
    system = assemble(planar_chain([1.0] * n, [1.0] * n, name=f"chain{n}"))
    x0 = np.zeros(system.nx)
    x0[0], x0[-1] = 0.3, 0.5
    return system, x0


def _old_columns(system, x0, compile_, n=200, dt=1e-3):
    """The states-only run, then the column loops over ``outputs`` and ``energy``."""
    fns = SystemFunctions(system)
    run = fastrun.make_run(rk_step_function(simrun._augmented(fns)), compile=compile_)
    xa0 = np.r_[x0, 0.0, 0.0]
    X = np.column_stack([xa0, run(xa0, np.zeros(system.primary.nq), dt, n)])[:-2]
    A, W = make_map(fns.outputs, compile=compile_)(X, np.zeros((system.primary.nq, n + 1)))
    T, V, _ = make_map(fns.energy, compile=compile_)(X)
    return X, A, W, T.reshape(-1), V.reshape(-1)


@pytest.mark.parametrize("compile_", [None, False])
@pytest.mark.parametrize("which", ["thesis", "split chain"])
def test_simulate_columns_are_those_of_the_separate_loops(cache, which, compile_):
    """simulate's columns and energy come from the step's second output: bit for bit what the states-only run
    and the separate column loops give (the thesis model has equipment wrenches; the chain's step splits)."""
    if compile_ is None and codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    if which == "thesis":
        c = get_case("two-link-smd", "intermediate")
        system, x0 = c.system, c.x0
    else:
        system, x0 = _chain(N_SPLIT)
    traj = simrun.simulate(system, x0, t_end=0.2, dt=1e-3, method="rk4", compile=compile_,
                           functions=SystemFunctions(system))
    X, A, W, T, V = _old_columns(system, x0, compile_)
    ref = simrun.trajectory_from_states(system, SystemFunctions(system), traj.time, X,
                                        np.zeros((system.primary.nq, X.shape[1])), outputs=(A, W))
    assert set(traj.columns) >= set(ref.columns)
    for name in ref.columns:
        np.testing.assert_array_equal(traj.columns[name], ref.columns[name], err_msg=name)
    E = T + V
    assert traj.meta["energy"]["E0_J"] == E[0] and traj.meta["energy"]["E_end_J"] == E[-1]


@needs_cc
def test_run_with_outputs_equals_vm_and_ends_at_the_final_state(cache):
    """``(X, Y)``: Y[:, k] is ``y`` at the k-th state (x0 first), given the derivative there, also with
    per-step inputs and steps."""
    x, u, h = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("h")
    ode = ca.Function("osc", [x, u], [ca.vertcat(x[1], -ca.sin(x[0]) + u)])
    xdot = ca.SX.sym("xdot", 2)
    y = ca.Function("y", [x, u, xdot], [ca.vertcat(x[0] * x[1], ca.cos(x[0]) + u, xdot[1])])
    step = rk_step_function(ode, outputs=y)
    fast, slow = fastrun.make_run(step), fastrun.make_run(step, compile=False)
    assert fast.compiled and fast.ny == 3
    rng = np.random.default_rng(1)
    n = 50
    for U, H in [(0.3, 1e-2), (rng.normal(size=(1, n)), 1e-2 * (1 + rng.random(n)))]:
        X, Y = fast([0.4, -0.1], U, H, n)
        Xs, Ys = slow([0.4, -0.1], U, H, n)
        np.testing.assert_array_equal(X, Xs)
        np.testing.assert_array_equal(Y, Ys)
        states = np.column_stack([[0.4, -0.1], X])
        inputs = np.broadcast_to(np.asarray(U, float).reshape(1, -1), (1, n))
        inputs = np.column_stack([inputs, inputs[:, -1]])  # the final sample uses the last step's input
        expected = np.asarray(y.map(n + 1)(states, inputs, ode.map(n + 1)(states, inputs)), float)
        np.testing.assert_array_equal(Y, expected)


@needs_cc
def test_split_library_is_the_one_unit_library_bit_for_bit(cache, monkeypatch):
    """A long step's library from two units runs exactly as the same code compiled as one unit."""
    system, x0 = _chain(N_SPLIT)
    fns = SystemFunctions(system)
    aug, outs = simrun._augmented(fns), simrun._sample_outputs(fns, inline=False)
    src, _ = fastrun.run_source(rk_step_function(aug, outputs=outs))
    assert isinstance(src, tuple) and len(src) == 2, "the step did not split"
    two = fastrun.make_run(rk_step_function(aug, outputs=outs))
    monkeypatch.setattr(split, "SPLIT_MIN_INSTRUCTIONS", 10 ** 9)
    step_one = rk_step_function(aug, outputs=outs)
    assert isinstance(fastrun.run_source(step_one)[0], str)
    one = fastrun.make_run(step_one)
    xa0, tau = np.r_[x0, 0.0, 0.0], np.zeros(system.primary.nq)
    for a, b in zip(two(xa0, tau, 1e-3, 100), one(xa0, tau, 1e-3, 100)):
        np.testing.assert_array_equal(a, b)
    assert len(list(cache.glob("*.so"))) == 2


@needs_cc
def test_two_unit_builds_are_reproducible_and_failures_name_the_kernel(tmp_path):
    system, _ = _chain(N_SPLIT)
    fns = SystemFunctions(system)
    outs = simrun._sample_outputs(fns, inline=False)
    src, _ = fastrun.run_source(rk_step_function(simrun._augmented(fns), outputs=outs))
    cc = codegen.find_compiler()
    a = codegen.build_library(src, label="a", directory=tmp_path / "a", compiler=cc).read_bytes()
    b = codegen.build_library(src, label="b", directory=tmp_path / "b", compiler=cc).read_bytes()
    assert a == b
    with pytest.raises(codegen.CompilationError, match="'broken'"):
        codegen.build_library((src[0], src[1] + "\nthis is not C;\n"), label="broken", directory=tmp_path / "c",
                              compiler=cc)
    assert not list((tmp_path / "c").glob("*.so"))  # nothing half-built is left to load


def test_default_flags_follow_the_longest_unit():
    short, long_ = "x" * 100, "x" * (compiler.LARGE_SOURCE + 1)
    assert compiler.default_flags(short) == compiler.DEFAULT_FLAGS
    assert compiler.default_flags((short, long_)) == compiler.LARGE_FLAGS
    assert compiler.default_flags(long_, ["-O3"]) == ("-O3",)  # named flags are used as given
    cc = codegen.Compiler("/usr/bin/cc", "cc 1")
    assert codegen.cache_key((short, short), cc, ["-O1"]) != codegen.cache_key(short + short, cc, ["-O1"])


@pytest.mark.parametrize("compile_", [None, False])
def test_called_ode_outputs_take_the_stage_accelerations_and_match_the_wrench_loop(cache, compile_):
    """A step that calls its ODE (forced here on the thesis model, which has equipment) reads the accelerations
    from the first stage and walks the tree once more for the wrenches: the same columns as the separate
    ``outputs`` loop, accelerations and energy exactly, wrenches to round-off (another pass order)."""
    if compile_ is None and codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    c = get_case("two-link-smd", "intermediate")
    system, x0 = c.system, c.x0
    fns = SystemFunctions(system)
    aug = simrun._augmented(fns)
    step = rk_step_function(aug, inline=False, outputs=simrun._sample_outputs(fns, inline=False))
    xa0, tau = np.r_[x0, 0.0, 0.0], np.zeros(system.primary.nq)
    XS, Y = fastrun.make_run(step, compile=compile_)(xa0, tau, 1e-3, 200)
    X = np.column_stack([xa0, XS])[:-2]
    A, W, T, V = simrun._split_outputs(system, Y)
    A_ref, W_ref = make_map(fns.outputs, compile=compile_)(X, np.zeros((system.primary.nq, X.shape[1])))
    T_ref, V_ref, _ = make_map(fns.energy, compile=compile_)(X)
    np.testing.assert_array_equal(A, A_ref)
    np.testing.assert_array_equal(T, T_ref.reshape(-1))
    np.testing.assert_array_equal(V, V_ref.reshape(-1))
    assert W.shape == W_ref.shape == (6, 201)
    np.testing.assert_allclose(W, W_ref, rtol=0, atol=1e-12 * np.max(np.abs(W_ref)))


# --- a library built in the background while the run goes on in the VM ----------------------------------
def _osc_step():
    x, u, h = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("h")
    ode = ca.Function("bg_osc", [x, u], [ca.vertcat(x[1], -ca.sin(x[0]) + u)])
    xdot = ca.SX.sym("xdot", 2)
    return rk_step_function(ode, outputs=ca.Function("y", [x, u, xdot], [ca.vertcat(ca.cos(x[0]), xdot[1])]))


@pytest.fixture
def held_build(monkeypatch):
    """Builds finish compiling, then wait for ``release`` before the library is renamed into place."""
    import threading

    release, compiled = threading.Event(), threading.Event()
    real = compiler.compile_units

    def held(*a, **k):
        real(*a, **k)
        compiled.set()
        assert release.wait(60)

    monkeypatch.setattr(codegen, "compile_units", held)
    monkeypatch.setattr(fastrun, "BACKGROUND_MIN_SOURCE", 0)  # the small test steps build in the background too
    yield release, compiled
    release.set()


@needs_cc
def test_background_build_runs_in_the_vm_first_and_never_loads_a_partial_library(cache, held_build):
    release, compiled = held_build
    step = _osc_step()
    src, _ = fastrun.run_source(step)
    run = fastrun.make_run(step, background=True)
    assert compiled.wait(60)  # the library exists, complete, in the build folder, not yet under its name
    assert codegen.lookup_library(src, compiler=codegen.find_compiler()) is None
    assert not list(cache.glob("*.so"))
    X1, Y1 = run([0.4, -0.1], 0.3, 1e-2, 100)
    assert run.last_vm_steps == 100
    release.set()
    run._lib.wait()
    X2, Y2 = run([0.4, -0.1], 0.3, 1e-2, 100)
    assert run.last_vm_steps == 0 and run._loop() is not None
    np.testing.assert_array_equal(X1, X2)
    np.testing.assert_array_equal(Y1, Y2)
    assert codegen.lookup_library(src, compiler=codegen.find_compiler()) is not None


@needs_cc
def test_run_switches_from_the_vm_to_the_library_mid_run_with_the_same_numbers(cache, monkeypatch):
    from equipoise.codegen.background import BackgroundLibrary

    monkeypatch.setattr(fastrun, "BACKGROUND_MIN_SOURCE", 0)
    step = _osc_step()
    reference = fastrun.make_run(step, compile=False)
    run = fastrun.make_run(step, background=True)
    assert isinstance(run._lib, BackgroundLibrary)
    run._lib.wait()
    real_get, calls = BackgroundLibrary.get, []

    def late(self):  # not there for the first two chunks (16 and 32 steps)
        calls.append(1)
        return None if len(calls) <= 2 else real_get(self)

    monkeypatch.setattr(BackgroundLibrary, "get", late)
    U = np.sin(np.arange(300) * 0.05)[None, :]
    H = 1e-2 * (1 + 0.1 * np.cos(np.arange(300)))
    X, Y = run([0.4, -0.1], U, H, 300)
    assert run.last_vm_steps == 48
    Xr, Yr = reference([0.4, -0.1], U, H, 300)
    np.testing.assert_array_equal(X, Xr)
    np.testing.assert_array_equal(Y, Yr)


@needs_cc
def test_background_compile_failure_is_raised_by_the_run(cache, monkeypatch):
    def broken(units, flags, tmp, cc, label):
        raise codegen.CompilationError(f"gcc failed on generated code for '{label}'")

    monkeypatch.setattr(codegen, "compile_units", broken)
    monkeypatch.setattr(fastrun, "BACKGROUND_MIN_SOURCE", 0)
    run = fastrun.make_run(_osc_step(), background=True)
    run._lib._thread.join()
    with pytest.raises(codegen.CompilationError, match="failed on generated code"):
        run([0.4, -0.1], 0.3, 1e-2, 10)


@needs_cc
def test_first_simulate_with_an_empty_cache_reports_its_vm_steps(cache, held_build):
    release, _ = held_build
    system, x0 = _chain(3)
    traj = simrun.simulate(system, x0, t_end=0.05, dt=1e-3, method="rk4", functions=SystemFunctions(system))
    assert traj.meta["solver"]["compiled"] is False and traj.meta["solver"]["vm_steps"] == 50
    release.set()


@needs_cc
def test_a_short_build_is_not_put_in_the_background(cache):
    run = fastrun.make_run(_osc_step(), background=True)
    assert run._loop() is not None  # built at once: a small step is no wait worth hiding
