"""Compiled kernels and their cache.

The VM is the independent reference for the compiled path: generated C must
give the same numbers (1e-12, in practice bit-identical since both evaluate
the same expression graph in double precision).
"""

import logging
import os

import casadi as ca
import numpy as np
import pytest

from equipoise import codegen
from equipoise.cases import get_case
from equipoise.integrate import rk_step_function
from equipoise.monolithic import SystemFunctions
from equipoise.simulate import simulate

needs_cc = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler on this machine")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "kernels"
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(d))
    return d


def _step(variant="horizontal"):
    return rk_step_function(SystemFunctions(get_case("two-link-smd", variant).system).ode)


@needs_cc
def test_compiled_equals_vm_on_random_inputs(cache):
    f = _step()
    g = codegen.compiled(f)
    assert g.is_a("External") and not f.is_a("External")
    rng = np.random.default_rng(0)
    for _ in range(50):
        x, u, h = rng.normal(size=6), rng.normal(size=2), 10 ** rng.uniform(-5, -2)
        np.testing.assert_allclose(np.asarray(g(x, u, h)), np.asarray(f(x, u, h)), rtol=1e-12, atol=1e-12)


@needs_cc
def test_cache_reused_and_invalidated(cache, monkeypatch):
    calls = []
    real = codegen.subprocess.run

    def spy(cmd, *a, **k):
        if "--version" not in cmd:
            calls.append(cmd)
        return real(cmd, *a, **k)

    monkeypatch.setattr(codegen.subprocess, "run", spy)
    codegen.compiled(_step())
    assert len(calls) == 1
    codegen.compiled(_step())  # the same model, rebuilt from scratch: nothing compiled
    assert len(calls) == 1
    codegen.compiled(_step("vertical"))  # same structure: same source and key (initial state is not in the step)
    assert len(calls) == 1
    from equipoise import SpringMassDamper, assemble, planar_chain
    other = assemble(planar_chain([1.2, 0.9], [1.2, 0.8]), [SpringMassDamper("smd", "tip2", mass=0.3, k=1000, c=30)])
    codegen.compiled(rk_step_function(SystemFunctions(other).ode))  # the model changed: a new library
    assert len(calls) == 2
    assert len(list(cache.glob("*.so"))) == 2
    assert (cache.stat().st_mode & 0o777) == 0o700


@needs_cc
def test_tampered_library_is_never_loaded(cache, caplog):
    f = _step()
    codegen.compiled(f)
    so = next(cache.glob("*.so"))
    so.write_bytes(so.read_bytes()[:-16] + b"\0" * 16)  # someone altered it
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen"):
        g = codegen.compiled(f)
    assert "does not match" in caplog.text
    x = np.linspace(-1, 1, 6)
    np.testing.assert_array_equal(np.asarray(g(x, [0, 0], 1e-3)), np.asarray(f(x, [0, 0], 1e-3)))


def test_insecure_cache_dir_is_refused(tmp_path, monkeypatch):
    d = tmp_path / "shared"
    d.mkdir(mode=0o777)
    os.chmod(d, 0o777)
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(d))
    with pytest.raises(codegen.CacheSecurityError, match="private"):
        codegen.ensure_private_dir(d)


def test_missing_compiler_falls_back_with_one_log_line(cache, monkeypatch, caplog):
    monkeypatch.setattr(codegen, "find_compiler", lambda name=None: None)
    monkeypatch.setattr(codegen, "_fallback_logged", False)
    f = _step()
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen"):
        g1 = codegen.compiled(f)
        g2 = codegen.compiled(f)
    assert g1 is f and g2 is f
    assert sum("virtual machine" in r.message for r in caplog.records) == 1


@needs_cc
def test_simulation_compiled_and_vm_identical(cache):
    c = get_case("two-link-smd", "intermediate")
    a = simulate(c.system, c.x0, t_end=0.5, dt=1e-3, method="rk4", compile=True)
    b = simulate(c.system, c.x0, t_end=0.5, dt=1e-3, method="rk4", compile=False)
    assert a.meta["solver"]["compiled"] and not b.meta["solver"]["compiled"]
    for name in a.names:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12)


@needs_cc
def test_generated_loop_equals_vm_loop(cache):
    """The generated C loop and ``mapaccum`` in the VM run the same steps: identical to 1e-12."""
    from equipoise.fastrun import make_run

    step = _step()
    fast, slow = make_run(step), make_run(step, compile=False)
    assert fast.compiled and not slow.compiled
    x0 = get_case("two-link-smd", "horizontal").x0
    np.testing.assert_allclose(fast(x0, [0.0, 0.0], 1e-3, 500), slow(x0, [0.0, 0.0], 1e-3, 500), rtol=1e-12, atol=1e-12)
    U = np.vstack([np.sin(np.arange(500) * 0.01), np.cos(np.arange(500) * 0.01)])  # a torque per step
    np.testing.assert_allclose(fast(x0, U, 1e-3, 500), slow(x0, U, 1e-3, 500), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("compile_", [True, False])
def test_loop_stops_at_first_non_finite_state(cache, compile_):
    from equipoise.fastrun import make_run
    from equipoise.integrate import NonFiniteStateError

    x, u, h = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("h")
    run = make_run(ca.Function("grow", [x, u, h], [x * x]), compile=compile_)
    with pytest.raises(NonFiniteStateError, match=r"t = 4 s"):
        run([1e20], [0.0], 1.0, 50)  # 1e20 -> 1e40 -> 1e80 -> 1e160 -> inf at step 4
