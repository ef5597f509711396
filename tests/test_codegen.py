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

from equipoise.codegen import cache as codegen
from equipoise.codegen import compiler
from equipoise.cases import get_case
from equipoise.integrate import rk_step_function
from equipoise.system.monolithic import SystemFunctions
from equipoise.simulation.run import simulate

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
    real = compiler.subprocess.run

    def spy(cmd, *a, **k):
        if "--version" not in cmd:
            calls.append(cmd)
        return real(cmd, *a, **k)

    monkeypatch.setattr(compiler.subprocess, "run", spy)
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
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen.cache"):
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
    monkeypatch.setattr(codegen, "_fallback_logged", set())
    f = _step()
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen.cache"):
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
    from equipoise.codegen.fastrun import make_run

    step = _step()
    fast, slow = make_run(step), make_run(step, compile=False)
    assert fast.compiled and not slow.compiled
    x0 = get_case("two-link-smd", "horizontal").x0
    np.testing.assert_allclose(fast(x0, [0.0, 0.0], 1e-3, 500), slow(x0, [0.0, 0.0], 1e-3, 500), rtol=1e-12, atol=1e-12)
    U = np.vstack([np.sin(np.arange(500) * 0.01), np.cos(np.arange(500) * 0.01)])  # a torque per step
    np.testing.assert_allclose(fast(x0, U, 1e-3, 500), slow(x0, U, 1e-3, 500), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("compile_", [True, False])
def test_loop_stops_at_first_non_finite_state(cache, compile_):
    from equipoise.codegen.fastrun import make_run
    from equipoise.integrate import NonFiniteStateError

    x, u, h = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("h")
    run = make_run(ca.Function("grow", [x, u, h], [x * x]), compile=compile_)
    with pytest.raises(NonFiniteStateError, match=r"t = 4 s"):
        run([1e20], [0.0], 1.0, 50)  # 1e20 -> 1e40 -> 1e80 -> 1e160 -> inf at step 4


def _impostor_bytes(tmp_path, f):
    """A valid library exporting ``f``'s symbols that computes something else (x -> 0 * x + 42)."""
    x, u, h = (ca.SX.sym(f.name_in(i), f.size1_in(i)) for i in range(3))
    fake = ca.Function(f.name(), [x, u, h], [0 * x + 42], f.name_in(), f.name_out())
    d = tmp_path / "impostor"
    return codegen.build_library(codegen.generate_source(fake), label="impostor", directory=d,
                                 compiler=codegen.find_compiler()).read_bytes()


@needs_cc
def test_library_swapped_after_verification_is_not_loaded(cache, tmp_path, monkeypatch):
    """Time of check to time of use: the file that was hashed is the file that is loaded.

    The cached library's directory entry is replaced right after its hash was taken
    (a hook on SHA-256 of ELF bytes); the kernel that runs must still be the verified one.
    """
    f = _step()
    codegen.compiled(f)  # build and cache
    so = next(cache.glob("*.so"))
    impostor = _impostor_bytes(tmp_path, f)
    real_sha256 = codegen.hashlib.sha256
    swapped = []

    class SwapAfterHash:
        def __init__(self, *a):
            self._h, self._elf = real_sha256(*a), False

        def update(self, data):
            self._elf = self._elf or bytes(data[:4]) == b"\x7fELF"
            self._h.update(data)

        def hexdigest(self):
            out = self._h.hexdigest()
            if self._elf and not swapped:
                tmp = so.with_suffix(".swap")
                tmp.write_bytes(impostor)
                os.replace(tmp, so)
                swapped.append(True)
            return out

    monkeypatch.setattr(codegen.hashlib, "sha256", SwapAfterHash)
    g = codegen.compiled(f)
    assert swapped, "the hook never fired: the library was not hashed"
    x = np.linspace(-1, 1, 6)
    np.testing.assert_array_equal(np.asarray(g(x, [0, 0], 1e-3)), np.asarray(f(x, [0, 0], 1e-3)))


@needs_cc
def test_concurrent_builds_of_one_kernel_both_succeed(cache, monkeypatch):
    """Two processes building the same kernel at once: the second finishes between the first's
    rename of the library and the write of its record.  Both must load a working kernel
    (builds are reproducible, and each loads the file it built)."""
    f = _step()
    source = codegen.generate_source(f)
    cc = codegen.find_compiler()
    real_replace = codegen.os.replace
    nested = []

    def replace(src, dst, *a, **k):
        real_replace(src, dst, *a, **k)
        if str(dst).endswith(".so") and not nested:
            nested.append(True)  # the other process: a whole build of the same source, now
            codegen.build_library(source, label="other process", compiler=cc)

    monkeypatch.setattr(codegen.os, "replace", replace)
    codegen.compiled(f, compiler=cc)
    assert nested
    monkeypatch.setattr(codegen.os, "replace", real_replace)
    g = codegen.compiled(f, compiler=cc)  # and the cache holds one consistent entry
    x = np.linspace(-1, 1, 6)
    np.testing.assert_array_equal(np.asarray(g(x, [0, 0], 1e-3)), np.asarray(f(x, [0, 0], 1e-3)))


@needs_cc
def test_builds_are_reproducible(tmp_path):
    """The same source and flags give the same library bytes (no temporary names baked in)."""
    src = codegen.generate_source(_step())
    cc = codegen.find_compiler()
    a = codegen.build_library(src, label="a", directory=tmp_path / "a", compiler=cc).read_bytes()
    b = codegen.build_library(src, label="b", directory=tmp_path / "b", compiler=cc).read_bytes()
    assert a == b


@needs_cc
def test_library_writable_by_others_is_rebuilt(cache, caplog):
    f = _step()
    codegen.compiled(f)
    so = next(cache.glob("*.so"))
    os.chmod(so, 0o722)
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen.cache"):
        codegen.compiled(f)
    assert "writable" in caplog.text
    assert (so.stat().st_mode & 0o022) == 0


def test_generate_source_leaves_the_working_directory_alone(monkeypatch, tmp_path):
    """No chdir (process-wide, unsafe with threads): the source comes back, cwd never moves."""
    seen = []
    real = os.chdir
    monkeypatch.setattr(os, "chdir", lambda p: (seen.append(p), real(p)))
    src = codegen.generate_source(_step())
    assert "casadi_real" in src and not seen
