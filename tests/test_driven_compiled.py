"""The driven solves through the generated C loop and through ``mapaccum`` in the VM.

The VM is the independent reference for the compiled path: both apply the same step
expression graph in double precision, so they agree to 1e-12 (in practice bit for bit).
"""

import casadi as ca
import numpy as np
import pytest

from equipoise.codegen import cache as codegen
from equipoise.cases import get_case
from equipoise.driven import SampledMotion, drive_primary, drive_secondary
from equipoise.codegen.fastrun import make_run
from equipoise.integrate import NonFiniteStateError
from equipoise.simulation.run import simulate

needs_cc = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler on this machine")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(tmp_path / "kernels"))


def _assert_same(a, b):
    assert a.names == b.names
    for name in a.names:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12, err_msg=name)


@needs_cc
@pytest.mark.parametrize("solver", ["frozen", "integrated"])
def test_drive_secondary_compiled_equals_vm(cache, solver):
    c = get_case("two-link-smd", "horizontal")
    ref = simulate(c.system, c.x0, t_end=0.5, dt=1e-3)
    motion = SampledMotion.from_trajectory(ref, ["theta1", "theta2"])
    fast = drive_secondary(c.system, motion=motion, method="frozen" if solver == "frozen" else "rk4")
    slow = drive_secondary(c.system, motion=motion, method="frozen" if solver == "frozen" else "rk4",
                           compile=False)
    assert fast.meta["driven"]["smd"]["compiled"] and not slow.meta["driven"]["smd"]["compiled"]
    _assert_same(fast, slow)
    assert {n: fast.units[n] for n in fast.names} == {n: ref.units[n] for n in fast.names}


@needs_cc
def test_drive_primary_compiled_equals_vm_on_a_non_uniform_grid(cache):
    """Per-step lengths reach the generated loop: a grid with steps from 0.5 to 1.5 ms."""
    c = get_case("two-link-smd", "intermediate")
    ref = simulate(c.system, c.x0, t_end=0.3, dt=5e-4)
    keep = np.r_[0, np.cumsum(np.tile([1, 2, 3], 200))]  # steps of 0.5, 1 and 1.5 ms
    keep = keep[keep < len(ref)]
    motion = SampledMotion(ref.time[keep], ("smd.r",), ref["smd.r"][keep], ref["smd.r_dot"][keep],
                           ref["smd.r_ddot"][keep])
    fast = drive_primary(c.system, c.x0, motion=motion)
    slow = drive_primary(c.system, c.x0, motion=motion, compile=False)
    assert fast.meta["compiled"] and not slow.meta["compiled"]
    _assert_same(fast, slow)
    assert {n: fast.units[n] for n in fast.names} == {n: ref.units[n] for n in fast.names}
    # and the run follows the reference (RK4 with steps up to 1.5 ms: observed 1e-10 rad)
    assert np.max(np.abs(fast["theta1"] - ref["theta1"][keep])) < 1e-8


@pytest.mark.parametrize("compile_", [True, False])
def test_non_finite_state_is_reported_at_its_time_with_per_step_lengths(cache, compile_):
    if compile_ and codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    x, u, h = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("h")
    run = make_run(ca.Function("grow", [x, u, h], [x * x]), compile=compile_)
    with pytest.raises(NonFiniteStateError, match=r"t = 11\.4 s"):  # inf after step 4: 10 + 0.1 + 0.2 + 0.4 + 0.7
        run([1e20], [0.0], [0.1, 0.2, 0.4, 0.7, 1.0, 1.0], 6, t0=10.0)
    with pytest.raises(ValueError, match="h must be one step or 6"):
        run([1.0], [0.0], [0.1, 0.2], 6)
    with pytest.raises(ValueError, match=r"u must be \(1,\) or \(1, 6\)"):
        run([1.0], np.zeros((1, 3)), 0.1, 6)


def test_repeated_drives_build_nothing_and_match_the_vm():
    """The second drive of one system reuses its compiled run and output loop (no generation, hashing or
    loading), and the compiled outputs equal the VM's (compile=False)."""
    from equipoise.driven import primary, secondary

    c = get_case("two-link-smd", "intermediate")
    s = c.system
    ref = simulate(s, c.x0, t_end=0.2, dt=1e-3, method="rk4")
    prim = list(s.primary.coordinate_names)
    items = [n for n in s.coordinate_names if n not in prim]
    m_sec, m_pri = SampledMotion.from_trajectory(ref, prim), SampledMotion.from_trajectory(ref, items)
    first = drive_secondary(s, None, motion=m_sec), drive_primary(s, c.x0, motion=m_pri)
    hits = secondary._compiled_item.cache_info().hits, primary._compiled_primary.cache_info().hits
    again = drive_secondary(s, None, motion=m_sec), drive_primary(s, c.x0, motion=m_pri)
    assert secondary._compiled_item.cache_info().hits == hits[0] + 1
    assert primary._compiled_primary.cache_info().hits == hits[1] + 1
    vm = drive_secondary(s, None, motion=m_sec, compile=False), drive_primary(s, c.x0, motion=m_pri, compile=False)
    for a, b, v in zip(first, again, vm):
        for n in a.names:
            np.testing.assert_array_equal(a[n], b[n])
            np.testing.assert_allclose(a[n], v[n], rtol=1e-12, atol=1e-12)
