"""Simulation driver: grid contract, errors, and agreement between the reference and RK4."""

import numpy as np
import pytest

from equipoise import SpringMassDamper, assemble, planar_chain, simulate
from equipoise.cases import get_case
from equipoise.errors import InputError
from equipoise.integrate import NonFiniteStateError
from equipoise.integrate.time_grid import time_grid


def test_grid_includes_every_multiple_of_dt():
    t = time_grid(3.0, 1e-3)
    assert t.size == 3001 and t[-1] == pytest.approx(3.0, abs=1e-15)
    with pytest.raises(ValueError, match="multiple"):
        time_grid(1.0, 0.3)
    with pytest.raises(ValueError):
        time_grid(1.0, -0.1)


def test_columns_follow_the_contract():
    c = get_case("two-link-smd", "intermediate")
    tr = simulate(c.system, c.x0, t_end=0.1, dt=0.01)
    expected = ["theta1", "theta1_dot", "theta1_ddot", "theta2", "theta2_dot", "theta2_ddot",
                "smd.r", "smd.r_dot", "smd.r_ddot", "smd.Fx", "smd.Fy", "smd.Fz", "smd.Mx", "smd.My", "smd.Mz"]
    assert tr.names == expected
    assert tr.units["theta1"] == "rad" and tr.units["smd.r"] == "m" and tr.units["smd.Fx"] == "N"


def test_rk4_converges_to_reference_at_fourth_order():
    """RK4 against the adaptive reference (rtol 1e-12): fitted order 4 ± 0.3 (two-link + SMD, 1 s)."""
    c = get_case("two-link-smd", "horizontal")
    ref = simulate(c.system, c.x0, t_end=1.0, dt=0.01, rtol=1e-12, atol=1e-14)
    hs = np.array([0.01, 0.005, 0.0025])
    errs = []
    for h in hs:
        tr = simulate(c.system, c.x0, t_end=1.0, dt=h, method="rk4")
        k = int(round(0.01 / h))
        errs.append(np.max(np.abs(tr["theta2"][::k] - ref["theta2"])))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - 4) < 0.3, (slope, errs)


def test_accelerations_are_consistent_with_velocities():
    """``c_ddot`` is the derivative of ``c_dot``.

    Central differences on the 1e-4 grid carry a truncation error of about
    h^2/6 * max abs third derivative of the rate, ~ 1e-8/6 * (100/s)^2 * 7 rad/s^2 ~ 1e-4
    (the spring-damper pole is at 100/s), so the tolerance is 1e-4 relative.
    """
    c = get_case("two-link-smd", "intermediate")
    tr = simulate(c.system, c.x0, t_end=0.2, dt=1e-4)
    for name in ("theta1", "smd.r"):
        fd = (tr[name + "_dot"][2:] - tr[name + "_dot"][:-2]) / 2e-4
        scale = np.abs(tr[name + "_ddot"]).max()
        assert np.max(np.abs(fd - tr[name + "_ddot"][1:-1])) < 1e-4 * scale


def test_bad_inputs():
    c = get_case("one-link")
    with pytest.raises(ValueError, match="entries"):
        simulate(c.system, np.zeros(5), t_end=1.0, dt=0.1)
    with pytest.raises(InputError, match=r"x0\[0\] = nan"):  # a bad input, not a failed run
        simulate(c.system, [np.nan, 0.0], t_end=1.0, dt=0.1)
    with pytest.raises(ValueError, match="unknown method"):
        simulate(c.system, c.x0, t_end=1.0, dt=0.1, method="rk45")
    # a non-finite input or tolerance is refused up front, not reported as a 'stiff' or diverging run
    with pytest.raises(ValueError, match="tau must be 1 finite"):
        simulate(c.system, c.x0, t_end=1.0, dt=0.1, tau=[np.nan])
    for opts in ({"rtol": 0.0}, {"atol": -1e-12}, {"rtol": np.inf}, {"max_steps_per_output": 0}):
        with pytest.raises(ValueError, match=next(iter(opts))):
            simulate(c.system, c.x0, t_end=1.0, dt=0.1, **opts)
    with pytest.raises(ValueError, match="samples"):  # 1e18 samples: a clear error, not a MemoryError
        time_grid(1e9, 1e-9)


def test_divergence_is_raised_not_returned():
    """Explicit Euler on a stiff spring at a large step blows up: an error, never NaN results."""
    sysm = assemble(planar_chain([1.0], [1.0]), [SpringMassDamper("smd", "tip1", mass=0.01, k=1e6, c=0.0)])
    x0 = sysm.initial_state([0.0])
    x0[1] = 0.01
    with pytest.raises(NonFiniteStateError):
        simulate(sysm, x0, t_end=20.0, dt=0.01, method="euler")


def test_reference_that_cannot_finish_raises_typed_error():
    from equipoise.simulation.run import IntegrationError

    c = get_case("two-link-smd", "horizontal")
    with pytest.raises(IntegrationError, match="CV_TOO_MUCH_WORK"):
        simulate(c.system, c.x0, t_end=1.0, dt=1e-2, max_steps_per_output=2)


def test_repeated_runs_share_one_set_of_functions():
    """A system's Functions are built once (systems are immutable): a second simulate() rebuilds
    nothing and gives the same numbers; another system gets its own."""
    from equipoise.system.monolithic import SystemFunctions

    c = get_case("two-link-smd", "horizontal")
    assert SystemFunctions.of(c.system) is SystemFunctions.of(c.system)
    assert SystemFunctions.of(get_case("two-link-smd", "horizontal").system) is not SystemFunctions.of(c.system)
    a = simulate(c.system, c.x0, t_end=0.05, dt=1e-3, method="rk4")
    b = simulate(c.system, c.x0, t_end=0.05, dt=1e-3, method="rk4", functions=SystemFunctions(c.system))
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name])
