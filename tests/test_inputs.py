"""Every mode checks its initial state and actuator input in one place, with the same typed error."""

import numpy as np
import pytest

import equipoise as eq
from equipoise.errors import InputError, RunError
from equipoise.integrate import RK4, ButcherTableau


@pytest.fixture(scope="module")
def case():
    return eq.get_case("two-link-smd", "horizontal")


def _modes(c, *, x0=None, tau=None):
    """Each mode called the documented way, with a possibly bad ``x0`` or ``tau``."""
    x0 = c.x0 if x0 is None else x0
    t = np.linspace(0.0, 0.01, 11)
    body = eq.SampledMotion(t, c.system.primary.coordinate_names, *(np.zeros((2, t.size)),) * 3)
    return {
        "simulate": lambda: eq.simulate(c.system, x0, t_end=0.01, dt=1e-3, tau=tau),
        "simulate rk4": lambda: eq.simulate(c.system, x0, t_end=0.01, dt=1e-3, method="rk4", tau=tau),
        "cosimulate": lambda: eq.cosimulate(c.system, x0, t_end=0.01, dt=1e-3, scheme="implicit", tau=tau),
        "simulate_batch": lambda: eq.simulate_batch(c.system, x0, variants={"smd.k": [900.0, 1100.0]},
                                                    t_end=0.01, dt=1e-3, tau=tau),
        "drive_primary": lambda: eq.drive_primary(
            c.system, x0, motion=eq.SampledMotion(t, ("smd.r",), *(np.zeros((1, t.size)),) * 3), tau=tau),
        "drive_secondary": lambda: eq.drive_secondary(c.system, motion=body),
    }


@pytest.mark.parametrize("mode", ["simulate", "simulate rk4", "cosimulate", "simulate_batch", "drive_primary"])
def test_nan_tau_is_the_same_input_error_in_every_mode(case, mode):
    with pytest.raises(InputError, match="tau must be 2 finite numbers"):
        _modes(case, tau=[0.0, np.nan])[mode]()


@pytest.mark.parametrize("mode", ["simulate", "simulate rk4", "cosimulate", "simulate_batch", "drive_primary"])
def test_bad_x0_is_the_same_input_error_in_every_mode(case, mode):
    x0 = np.array(case.x0, float)
    x0[1] = np.inf
    with pytest.raises(InputError, match=r"x0\[1\] = inf"):
        _modes(case, x0=x0)[mode]()
    with pytest.raises(InputError, match="entries"):
        _modes(case, x0=np.zeros(3))[mode]()


def test_input_errors_are_value_errors_and_not_run_errors():
    assert issubclass(InputError, ValueError) and not issubclass(InputError, RunError)


def test_one_method_convention(case):
    """A fixed-step integrator is ``method=``: a name or a tableau, in every mode, the same numbers."""
    mine = ButcherTableau("my-rk4", 4, RK4.A, RK4.b, RK4.c)
    a = eq.simulate(case.system, case.x0, t_end=0.02, dt=1e-3, method="rk4")
    b = eq.simulate(case.system, case.x0, t_end=0.02, dt=1e-3, method=mine)
    assert np.array_equal(a["theta1"], b["theta1"]) and b.meta["solver"]["tableau"] == "my-rk4"
    ca = eq.cosimulate(case.system, case.x0, t_end=0.02, dt=1e-3, scheme="implicit", primary="rk4").trajectory
    cb = eq.cosimulate(case.system, case.x0, t_end=0.02, dt=1e-3, scheme="implicit", primary=mine).trajectory
    assert np.array_equal(ca["theta1"], cb["theta1"])
    ba = eq.simulate_batch(case.system, case.x0, variants={"smd.k": [1000.0]}, t_end=0.02, dt=1e-3)
    bb = eq.simulate_batch(case.system, case.x0, variants={"smd.k": [1000.0]}, t_end=0.02, dt=1e-3, method=mine)
    assert np.array_equal(ba.states, bb.states)
    assert np.allclose(ba.states[0, 0], a["theta1"], rtol=0, atol=1e-12)
    for bad in ("rk45", 4, None):
        with pytest.raises(InputError, match="fixed-step method"):
            eq.simulate_batch(case.system, case.x0, variants={"smd.k": [1000.0]}, t_end=0.02, dt=1e-3, method=bad)


def test_top_level_names_each_mode():
    for name in ("simulate", "cosimulate", "drive_secondary", "drive_primary", "predict", "simulate_batch",
                 "load_run", "get_case", "load_scenario", "Trajectory", "EquipoiseError", "human", "load_model",
                 "mass_report", "InputSignal", "PDController", "run_sweep", "load_sweep"):
        assert callable(getattr(eq, name)), name
    assert eq.simulate.__module__ == "equipoise.simulation.run"
    with pytest.raises(AttributeError):
        eq.no_such_name  # noqa: B018
