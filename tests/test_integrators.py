"""Integrators: tableau validity and measured convergence orders (diffrax's ``test_ode_order``).

Independent reference: the closed-form solution of a damped linear
oscillator, ``x'' + 2ζω x' + ω² x = 0``.  The fitted slope of log(error)
against log(h) must match each method's order to within 0.25 (the fit is over
a range of h where round-off is negligible).
"""

import casadi as ca
import numpy as np
import pytest

from equipoise.integrate import TABLEAUX, ButcherTableau, FixedStepper, NonFiniteStateError, rk_step_function


def _oscillator():
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    w, z = 3.0, 0.1
    return ca.Function("osc", [x, u], [ca.vertcat(x[1], -2 * z * w * x[1] - w**2 * x[0] + u)]), w, z


def _exact(t, w, z):
    wd = w * np.sqrt(1 - z**2)
    # x(0) = 1, x'(0) = 0
    return np.exp(-z * w * t) * (np.cos(wd * t) + z * w / wd * np.sin(wd * t))


@pytest.mark.parametrize("name", sorted(TABLEAUX))
def test_order(name):
    tab = TABLEAUX[name]
    ode, w, z = _oscillator()
    step = rk_step_function(ode, tab)
    T = 2.0
    hs = np.array([0.02, 0.01, 0.005, 0.0025]) if tab.order < 4 else np.array([0.04, 0.02, 0.01, 0.005])
    errs = []
    for h in hs:
        n = int(round(T / h))
        X = np.asarray(step.mapaccum(n)([1.0, 0.0], 0.0, h))
        t = h * np.arange(1, n + 1)
        errs.append(np.max(np.abs(X[0] - _exact(t, w, z))))  # max over the run, not one point
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - tab.order) < 0.25, (name, slope, errs)


def test_stepper_matches_mapaccum_and_rolls_back():
    ode, w, z = _oscillator()
    st = FixedStepper(ode, h=0.01)
    st.init(0.0, [1.0, 0.0])
    snap = st.snapshot()
    xs = [st.step([0.0]) for _ in range(10)]
    X = np.asarray(rk_step_function(ode).mapaccum(10)([1.0, 0.0], 0.0, 0.01))
    np.testing.assert_array_equal(np.array(xs).T, X)
    st.restore(snap)
    assert st.t == 0.0 and np.array_equal(st.x, [1.0, 0.0])


def test_substeps_equal_smaller_steps():
    ode, _, _ = _oscillator()
    a = FixedStepper(ode, h=0.01, substeps=4)
    b = FixedStepper(ode, h=0.0025)
    a.init(0.0, [1.0, 0.0])
    b.init(0.0, [1.0, 0.0])
    a.step([0.0])
    for _ in range(4):
        b.step([0.0])
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-15)
    assert a.t == pytest.approx(0.01)


def test_non_finite_state_raises_and_keeps_state():
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u", 1)
    blow = ca.Function("blow", [x, u], [x**3])
    st = FixedStepper(blow, h=1.0)
    st.init(0.0, [1e120])
    with pytest.raises(NonFiniteStateError):
        st.step([0.0])
    assert st.x[0] == 1e120 and st.t == 0.0


def test_bad_tableau_rejected():
    with pytest.raises(ValueError, match="strictly lower"):
        ButcherTableau("bad", 1, [[1.0]], [1.0], [1.0])
    with pytest.raises(ValueError, match="sum"):
        ButcherTableau("bad", 1, [[0.0]], [0.5], [0.0])


def test_step_calling_the_ode_equals_the_inlined_step():
    """A large ODE is called once per stage (short generated code, fast builds) rather than inlined: the same
    numbers, and the default picks it only above the size threshold."""
    import casadi as ca

    from equipoise.cases import get_case
    from equipoise.integrate import steppers
    from equipoise.system.monolithic import SystemFunctions

    ode = SystemFunctions(get_case("two-link-smd", "intermediate").system).ode
    rng = np.random.default_rng(2)
    x, u = rng.normal(size=6), rng.normal(size=2)
    inlined = steppers.rk_step_function(ode, inline=True)
    called = steppers.rk_step_function(ode, inline=False)
    assert inlined.is_a("SXFunction") and called.is_a("MXFunction")
    np.testing.assert_allclose(np.asarray(called(x, u, 1e-3)), np.asarray(inlined(x, u, 1e-3)), rtol=1e-14, atol=1e-15)
    assert steppers.rk_step_function(ode).is_a("SXFunction")  # small: inlined
    y = ca.SX.sym("y", 2)
    big_rhs = y
    for k in range(steppers.INLINE_MAX_INSTRUCTIONS // 4 + 1):
        big_rhs = ca.sin(big_rhs) * (1 + 1e-3 * k)
    big = ca.Function("big", [y, ca.SX.sym("u", 1)], [big_rhs])
    assert big.n_instructions() > steppers.INLINE_MAX_INSTRUCTIONS
    assert steppers.rk_step_function(big).is_a("MXFunction")
