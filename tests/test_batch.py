"""Batches of parameter variants: one compiled step, many variants.

Independent reference: each variant rebuilt as its own numeric model and
simulated by the ordinary driver.  Same method and step, so agreement is to
round-off (1e-12).
"""

import numpy as np
import pytest
from equipoise import Pendulum, SpringMassDamper, assemble, planar_chain, simulate
from equipoise.simulation.batch import evaluate_batch, parametric_ode, simulate_batch
from equipoise.cases import get_case
from equipoise.errors import InputError


def test_variants_equal_rebuilt_models():
    c = get_case("two-link-smd", "horizontal")
    var = {"smd.k": [200.0, 1000.0, 5000.0], "smd.c": [1.0, 30.0, 10.0], "smd.mass": [0.1, 0.2, 1.5]}
    res = simulate_batch(c.system, c.x0, variants=var, t_end=0.5, dt=1e-3, threads=2)
    for b in range(3):
        s = assemble(c.system.primary, [SpringMassDamper("smd", "tip2", mass=var["smd.mass"][b],
                                                         k=var["smd.k"][b], c=var["smd.c"][b])])
        tr = simulate(s, c.x0, t_end=0.5, dt=1e-3, method="rk4")
        for name in ("theta1", "theta2", "smd.r"):
            np.testing.assert_allclose(res.coordinate(name)[b], tr[name], rtol=1e-12, atol=1e-12)


def test_pendulum_and_initial_states_per_variant():
    arm = planar_chain([1.0], [1.0])
    system = assemble(arm, [Pendulum("p", "tip1", mass=0.5, length=0.4, c_hinge=0.1)])
    X0 = np.array([[0.1, 0.0, 0.0, 0.0], [0.2, 0.3, 0.0, 0.0]])
    res = simulate_batch(system, X0, variants={"p.mass": [0.5, 2.0]}, t_end=0.2, dt=1e-3)
    s2 = assemble(arm, [Pendulum("p", "tip1", mass=2.0, length=0.4, c_hinge=0.1)])
    tr = simulate(s2, X0[1], t_end=0.2, dt=1e-3, method="rk4")
    np.testing.assert_allclose(res.coordinate("p.phi")[1], tr["p.phi"], rtol=1e-12, atol=1e-12)


def test_unknown_parameter_is_a_clear_error():
    c = get_case("two-link-smd")
    with pytest.raises(InputError, match="can vary mass, k, c"):
        parametric_ode(c.system, ["smd.length"])
    with pytest.raises(InputError, match="no equipment 'pack'"):
        parametric_ode(c.system, ["pack.k"])


def test_evaluate_batch_maps_over_columns():
    c = get_case("two-link-smd", "intermediate")
    ode = parametric_ode(c.system, ["smd.k"])
    X = np.random.default_rng(0).normal(size=(6, 40))
    U = np.vstack([np.zeros((2, 40)), np.linspace(100, 2000, 40)])
    out = evaluate_batch(ode, X, U)
    for j in (0, 17, 39):
        np.testing.assert_allclose(out[:, j], np.asarray(ode(X[:, j], U[:, j])).ravel(), rtol=1e-14)


def test_variant_values_are_checked_like_the_items_own():
    """A variant is a model: a negative mass or stiffness, or a NaN, is refused (naming the variant)
    rather than simulated; arrays of different lengths are a clear error."""
    c = get_case("two-link-smd", "horizontal")
    for bad, message in (({"smd.mass": [0.2, -0.1]}, r"smd.mass\[1\] = -0.1: must be > 0"),
                         ({"smd.k": [np.nan]}, r"smd.k\[0\] = nan: must be finite and >= 0"),
                         ({"smd.c": [1.0, -3.0]}, r"smd.c\[1\] = -3.0: must be finite and >= 0"),
                         ({"smd.k": [1.0, 2.0], "smd.c": [1.0]}, "same number of values")):
        with pytest.raises(ValueError, match=message):
            simulate_batch(c.system, c.x0, variants=bad, t_end=0.01, dt=1e-3)


def test_payload_mass_variant_equals_the_payload_built_with_that_mass():
    """A variant sets the parameter the item's constructor takes: RigidPayload(mass=m, com, I_c) keeps
    its com and I_c whatever m is, so the 'tool.mass' variant must too (it scaled I_c with m).
    Same method and step: agreement to round-off, 1e-12."""
    from equipoise import RigidPayload

    arm = planar_chain([1.0, 0.8], [1.0, 0.5])
    I_c = np.diag([0.02, 0.05, 0.06])

    def payload(mass):
        return RigidPayload("tool", "tip2", mass=mass, com=(0.1, 0.05, 0.0), I_c=I_c)

    system = assemble(arm, [payload(0.5)])
    x0 = system.initial_state([0.3, -0.2])
    res = simulate_batch(system, x0, variants={"tool.mass": [0.5, 3.0]}, t_end=0.3, dt=1e-3, threads=1)
    for b, mass in enumerate((0.5, 3.0)):
        tr = simulate(assemble(arm, [payload(mass)]), x0, t_end=0.3, dt=1e-3, method="rk4")
        for name in ("theta1", "theta2"):
            np.testing.assert_allclose(res.coordinate(name)[b], tr[name], rtol=1e-12, atol=1e-12)


def test_evaluate_batch_is_the_compiled_loop_over_threads():
    """Many columns (split over threads) and a broadcast single column give CasADi's own map's numbers."""
    c = get_case("two-link-smd", "intermediate")
    ode = parametric_ode(c.system, ["smd.k"])
    n = 9000
    X = np.random.default_rng(1).normal(size=(6, n))
    u = np.array([0.5, -0.2, 800.0])
    ref = np.asarray(ode.map(n)(X, np.tile(u[:, None], (1, n))))
    np.testing.assert_allclose(evaluate_batch(ode, X, u, threads=2), ref, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(evaluate_batch(ode, X, u, compile=False), ref, rtol=1e-13, atol=1e-13)


def test_a_repeated_batch_builds_nothing():
    from equipoise.simulation import batch

    c = get_case("two-link-smd", "intermediate")
    v = {"smd.k": [800.0, 1200.0]}
    first = simulate_batch(c.system, c.x0, variants=v, t_end=0.05, dt=1e-3)
    hits = batch._batch_run.cache_info().hits
    again = simulate_batch(c.system, c.x0, variants={"smd.k": [900.0, 1100.0]}, t_end=0.05, dt=1e-3)
    assert batch._batch_run.cache_info().hits == hits + 1
    assert not np.array_equal(first.states, again.states)  # the variants themselves are not cached
