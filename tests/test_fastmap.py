"""Column-wise generated C loops (equipoise.codegen.fastmap) and their use in simulate.

CasADi's own ``Function.map`` in the VM is the independent reference: the
generated loop must give the same numbers (1e-12; in practice identical,
both evaluate the same expression graph in double precision).
"""

import casadi as ca
import numpy as np
import pytest

from equipoise.codegen import fastmap, fastrun
from equipoise.cases import get_case
from equipoise.codegen.cache import find_compiler
from equipoise.system.monolithic import SystemFunctions
from equipoise.simulation.run import simulate

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler on this machine")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(tmp_path / "kernels"))


@needs_cc
def test_map_equals_vm_on_random_columns(cache):
    fns = SystemFunctions(get_case("two-link-smd", "horizontal").system)
    rng = np.random.default_rng(1)
    X, U = rng.normal(size=(6, 40)), rng.normal(size=(2, 40))
    m = fastmap.make_map(fns.outputs)
    assert m.compiled
    got = m(X, U)
    want = [np.asarray(r) for r in fns.outputs.map(40)(X, U)]
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12)


@needs_cc
def test_structurally_sparse_outputs_are_densified(cache):
    x = ca.SX.sym("x", 2)
    # output 0 has a structural zero, output 1 is structurally zero altogether
    y = ca.SX(2, 1)
    y[0] = x[0] * x[1]
    f = ca.Function("f", [x], [y, ca.SX(1, 1)])
    assert not f.sparsity_out(0).is_dense()
    X = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    a, b = fastmap.make_map(f)(X)
    np.testing.assert_array_equal(a, [[4.0, 10.0, 18.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(b, np.zeros((1, 3)))
    a_vm, b_vm = fastmap.make_map(f, compile=False)(X)
    np.testing.assert_array_equal(a, a_vm)
    np.testing.assert_array_equal(b, b_vm)


def test_mismatched_columns_are_refused():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    m = fastmap.make_map(ca.Function("g", [x, y], [x + y]), compile=False)
    with pytest.raises(ValueError, match="same number of columns"):
        m(np.zeros((1, 3)), np.zeros((1, 4)))
    with pytest.raises(ValueError, match="takes 2 inputs"):
        m(np.zeros((1, 3)))


@needs_cc
def test_repeated_simulate_generates_nothing(cache, monkeypatch):
    c = get_case("two-link-smd")
    fns = SystemFunctions(c.system)
    first = simulate(c.system, c.x0, t_end=0.05, dt=1e-3, method="rk4", functions=fns)
    calls = []
    for mod in (fastmap, fastrun):
        real = mod.generate_source
        monkeypatch.setattr(mod, "generate_source", lambda f, real=real: calls.append(f.name()) or real(f))
    again = simulate(c.system, c.x0, t_end=0.05, dt=1e-3, method="rk4", functions=fns)
    assert calls == []
    for k in first.columns:
        np.testing.assert_array_equal(first.columns[k], again.columns[k])
    # a fresh SystemFunctions compiles again (from the cache) and gives the same numbers
    fresh = simulate(c.system, c.x0, t_end=0.05, dt=1e-3, method="rk4")
    assert calls
    vm = simulate(c.system, c.x0, t_end=0.05, dt=1e-3, method="rk4", compile=False)
    for k in first.columns:
        np.testing.assert_array_equal(first.columns[k], fresh.columns[k])
        np.testing.assert_allclose(first.columns[k], vm.columns[k], rtol=1e-12, atol=1e-12)


@needs_cc
def test_prebuild_compiles_what_is_missing_and_callers_then_load_it(cache, monkeypatch):
    from equipoise.codegen import cache as cg

    fns = SystemFunctions(get_case("two-link-smd", "horizontal").system)
    jobs = [fastmap.map_source(fns.energy)[1:], fastmap.map_source(fns.outputs)[1:]]
    cc = find_compiler()
    assert all(cg.lookup_library(src, compiler=cc) is None for src, _ in jobs)
    cg.prebuild(jobs)
    assert all(cg.lookup_library(src, compiler=cc) is not None for src, _ in jobs)

    def no_build(*a, **k):
        raise AssertionError("rebuilt a prebuilt library")

    monkeypatch.setattr(cg, "_build", no_build)
    cg.prebuild(jobs)  # nothing left to build
    X = np.random.default_rng(0).normal(size=(6, 5))
    T, V, P = fastmap.make_map(fns.energy)(X)  # loads the prebuilt library
    np.testing.assert_allclose(T.ravel(), np.asarray(fns.energy.map(5)(X)[0]).ravel(), rtol=1e-12)
