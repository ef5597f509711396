"""Co-simulation schemes against the monolithic reference (an independent solve of the assembled tree).

* Every scheme converges to the reference with its documented order, fitted as
  the slope of log(max error) against log(H) (diffrax's ``test_ode_order``).
* ``implicit`` stays stable and accurate where ``zoh`` diverges (heavy equipment).
* Several items on different bodies at once agree with the monolithic reference.
* Divergence and non-convergence raise the typed errors; no NaN is returned.

The reference is CVODES at rtol 1e-12 (its own error ~1e-10 rad here, below
every error fitted).  Horizons are short (0.5 s) to keep the file fast.
"""

import numpy as np
import pytest

from equipoise import Pendulum, PointMassSpring, SpringMassDamper, assemble, planar_chain, simulate
from equipoise.cases import get_case
from equipoise.coupling import (CosimMaster, CouplingDivergedError, CouplingNotConvergedError, Implicit, Iterate,
                                Partition, ZOH, cosimulate, initial_exchange)
from equipoise.coupling.interface import lagrange_weights
from equipoise.coupling.labels import parse_scheme
from equipoise.results.compare import compare, fit_order
from equipoise.studies.cosim import smd_variant
from equipoise.system.monolithic import SystemFunctions

T = 0.5
DTS = (1e-2, 5e-3, 2.5e-3)


def _ref(system, x0, dt, t_end=T):
    return simulate(system, x0, t_end=t_end, dt=dt, rtol=1e-12, atol=1e-14)


@pytest.fixture(scope="module")
def thesis():
    c = get_case("two-link-smd", "intermediate")
    return c.system, c.x0, Partition(c.system), {dt: _ref(c.system, c.x0, dt) for dt in DTS}


@pytest.fixture(scope="module")
def light():
    """The thesis's arm with a 0.02 kg SMD: added-mass ratio 0.083, inside extrapolation's bounds (1/3, 1/7)."""
    s = smd_variant(mass=0.02, k=100.0)
    x0 = s.initial_state([-np.pi / 4, 0.0])
    return s, x0, Partition(s), {dt: _ref(s, x0, dt) for dt in DTS}


def _max_theta_error(tr, ref):
    return compare(tr, ref, ["theta1", "theta2"]).max_abs_error()


# (scheme label, documented order, fixture).  extrapolate cannot run the thesis's case (ρ = 0.83 > 1/3).
ORDER_CASES = [("zoh-jacobi", 1, "thesis"), ("zoh-gauss-seidel", 1, "thesis"), ("extrapolate1-jacobi", 2, "light"),
               ("extrapolate2-gauss-seidel", 3, "light"), ("iterate2-aitken", 3, "thesis"),
               ("implicit1-c1", 2, "thesis"), ("implicit2-c0", 3, "thesis"), ("implicit3-c1", 4, "thesis")]


@pytest.mark.parametrize("label,order,which", ORDER_CASES, ids=[c[0] for c in ORDER_CASES])
def test_scheme_converges_with_its_order(label, order, which, request):
    system, x0, part, refs = request.getfixturevalue(which)
    scheme = parse_scheme(label)
    assert scheme.label == label and scheme.order == order
    errs = [_max_theta_error(cosimulate(system, x0, t_end=T, dt=dt, scheme=scheme, partition=part).trajectory,
                             refs[dt]) for dt in DTS]
    slope = fit_order(DTS, errs)
    # pre-asymptotic wiggle of a first-order scheme's error constant (zoh-gauss-seidel fits 0.8–1.1): ±0.35
    assert order - 0.35 < slope < order + 0.7, (label, slope, errs)
    assert errs[-1] < errs[0]


def test_implicit_meets_the_target_where_zoh_drifts(thesis):
    """At H = 1e-3 implicit (p = 3) is within 1e-8 rad of the reference; zoh is off by > 1e-5 (first order)."""
    system, x0, part, _ = thesis
    ref = _ref(system, x0, 1e-3)
    e_imp = compare(cosimulate(system, x0, t_end=T, dt=1e-3, scheme=Implicit(), partition=part).trajectory,
                    ref, ["theta1", "theta2", "smd.r"])
    e_zoh = _max_theta_error(cosimulate(system, x0, t_end=T, dt=1e-3, scheme=ZOH(), partition=part).trajectory, ref)
    assert e_imp.max_abs_error() < 1e-8
    assert e_zoh > 1e-5


def test_implicit_stable_where_zoh_diverges():
    """Heavy, stiff equipment: 2 kg (2.5× link 2) on k = 1e4 N/m, added-mass ratio ρ(−DG) ≈ 8.3 at H = 2 ms.

    zoh lags the algebraic loop, which amplifies by ρ per step: it diverges at any H.  implicit solves the
    loop and matches the reference to 1e-7 rad (fourth order at ωH ≈ 0.14, ω = √(k/m) = 71 rad/s).
    """
    s = smd_variant(mass=2.0, k=1e4)
    x0 = s.initial_state([-np.pi / 4, 0.0])
    part = Partition(s)
    with pytest.raises(CouplingDivergedError) as info:
        cosimulate(s, x0, t_end=T, dt=2e-3, scheme=ZOH(), partition=part)
    err = info.value
    assert err.scheme == "zoh-jacobi" and 0 < err.macro_step <= T / 2e-3 and "added-mass" in err.cause
    assert "implicit" in err.suggestion
    tr = cosimulate(s, x0, t_end=T, dt=2e-3, scheme=Implicit(), partition=part).trajectory
    assert _max_theta_error(tr, _ref(s, x0, 2e-3)) < 1e-7


def test_extrapolation_diverges_on_the_thesis_case(thesis):
    """The thesis's ρ = 0.83 exceeds extrapolation's loop bound 1/3 (p = 1): a typed error, never NaN results."""
    system, x0, part, _ = thesis
    with pytest.raises(CouplingDivergedError) as info:
        cosimulate(system, x0, t_end=T, dt=1e-3, scheme=parse_scheme("extrapolate1"), partition=part)
    assert info.value.scheme == "extrapolate1-jacobi" and "0.833" in info.value.cause and "0.333" in info.value.cause


def test_several_items_on_different_bodies():
    """A 3-link chain with an oblique SMD (link 1), an elastic pendulum (link 2) and a 3D point mass (link 3).

    Every coordinate agrees with the monolithic reference to 1e-8 at H = 1 ms (implicit, p = 3; the
    monolithic RK4 at the same step is within 3e-10), and zoh's error is three orders larger.
    """
    chain = planar_chain([0.7, 0.5, 0.6], [1.0, 0.8, 0.5])
    s = assemble(chain, [SpringMassDamper("smd", "tip1", mass=0.3, k=500, c=5, axis=(0.6, 0.8, 0)),
                         Pendulum("pend", "tip2", mass=0.4, length=0.3, elastic=True, k_rod=800, c_rod=2),
                         PointMassSpring("pack", "tip3", mass=0.5, k=(300, 400, 500), c=1.0)])
    x0 = s.initial_state([-0.3, 0.4, 0.2])
    part = Partition(s)
    ref = _ref(s, x0, 1e-3, t_end=0.3)
    res = cosimulate(s, x0, t_end=0.3, dt=1e-3, scheme=Implicit(), partition=part)
    errs = compare(res.trajectory, ref, list(s.coordinate_names))
    assert errs.max_abs_error() < 1e-8, errs
    # the exchanged wrenches are the monolithic ones at the co-simulated states, to the coupling accuracy
    for e in s.equipment:
        for comp in ("Fx", "Fy", "Fz", "Mz"):
            name = f"{e.name}.{comp}"
            assert np.max(np.abs(res.trajectory[name] - ref[name])) < 1e-5
    zoh = cosimulate(s, x0, t_end=0.3, dt=1e-3, scheme=ZOH(), partition=part)
    assert compare(zoh.trajectory, ref, list(s.coordinate_names)).max_abs_error() > 1e-5


def test_iterate_raises_when_its_tolerance_is_missed(thesis):
    system, x0, part, _ = thesis
    with pytest.raises(CouplingNotConvergedError) as info:
        cosimulate(system, x0, t_end=0.05, dt=1e-2 / 2, scheme=Iterate(max_iterations=2, rtol=1e-12, atol=0.0),
                   partition=part)
    assert info.value.scheme == "iterate3-aitken" and "tolerance" in info.value.cause


def test_initial_exchange_is_the_monolithic_wrench(thesis):
    """The t0 exchange (Aitken fixed point on kin/wrench) equals the assembled tree's wrench to round-off."""
    system, x0, part, _ = thesis
    W0, _ = initial_exchange(part, x0, np.zeros(2))
    _, W = SystemFunctions(system).outputs(x0, np.zeros(2))
    np.testing.assert_allclose(W0, np.asarray(W).ravel(), atol=1e-12)


def test_master_steps_equal_the_one_call_run(thesis):
    """CosimMaster (one Function call per step) reproduces the mapaccum run exactly; restore rolls back."""
    system, x0, part, _ = thesis
    scheme = Implicit()
    run = cosimulate(system, x0, t_end=0.02, dt=1e-3, scheme=scheme, partition=part).trajectory
    m = CosimMaster(system, scheme, dt=1e-3)
    m.init(0.0, x0)
    X = np.array([m.x] + [m.step() for _ in range(20)]).T
    for i, c in enumerate(system.coordinate_names):
        np.testing.assert_array_equal(X[i], run[c])
    snap = m.snapshot()
    a = m.step()
    m.restore(snap)
    np.testing.assert_array_equal(m.step(), a)


def test_compiled_loop_equals_the_vm(thesis):
    """The generated C loop over the macro step gives the VM's ``mapaccum`` numbers exactly."""
    from equipoise.codegen.cache import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler: cosimulate runs in the VM")
    system, x0, part, _ = thesis
    a = cosimulate(system, x0, t_end=0.1, dt=1e-3, scheme=Implicit(), partition=part, compile=True)
    b = cosimulate(system, x0, t_end=0.1, dt=1e-3, scheme=Implicit(), partition=part, compile=False)
    assert a.trajectory.meta["solver"]["compiled"] and not b.trajectory.meta["solver"]["compiled"]
    for n in a.trajectory.names:
        np.testing.assert_array_equal(a.trajectory[n], b.trajectory[n])


def test_energy_balance_and_quadratures(thesis):
    """The co-simulation's dissipated work (per-subsystem quadratures) matches the monolithic run's, and its
    energy balance error shrinks with the scheme's order (implicit p = 3: < 1e-7 J at H = 1 ms)."""
    system, x0, part, _ = thesis
    ref = simulate(system, x0, t_end=T, dt=1e-3, rtol=1e-12, atol=1e-14)
    res = cosimulate(system, x0, t_end=T, dt=1e-3, scheme=Implicit(), partition=part)
    e, er = res.trajectory.meta["energy"], ref.meta["energy"]
    assert abs(e["dissipated_J"] - er["dissipated_J"]) < 1e-7 * max(1.0, er["dissipated_J"])
    assert e["max_abs_balance_error_J"] < 1e-7
    steps = res.steps
    assert np.max(np.abs(steps["energy_balance_error"])) == pytest.approx(e["max_abs_balance_error_J"])
    zoh = cosimulate(system, x0, t_end=T, dt=1e-3, scheme=ZOH(), partition=part)
    assert zoh.trajectory.meta["energy"]["max_abs_balance_error_J"] > 100 * e["max_abs_balance_error_J"]


def test_lagrange_weights_reproduce_polynomials():
    nodes = (1.0, 0.0, -1.0, -2.0)
    rng = np.random.default_rng(3)
    c = rng.normal(size=4)
    for sigma in (0.0, 0.25, 0.5, 1.0, 1.7):
        vals = np.array([np.polyval(c, s) for s in nodes])
        assert lagrange_weights(nodes, sigma) @ vals == pytest.approx(np.polyval(c, sigma), abs=1e-12)


@pytest.mark.parametrize("label", ["zoh-jacobi", "zoh-gauss-seidel", "extrapolate1-jacobi", "extrapolate2-gauss-seidel",
                                   "iterate3-aitken", "iterate2-w0.5", "implicit3-c1", "implicit2-c0"])
def test_scheme_labels_round_trip(label):
    assert parse_scheme(label).label == label


def test_bad_scheme_names_are_errors():
    for bad in ("rk4", "zoh3", "implicit2-x", "extrapolate0"):
        with pytest.raises(ValueError):
            parse_scheme(bad)


def test_item_names_that_are_not_c_identifiers_cosimulate():
    """An item named 'my-smd' co-simulates (Function names are sanitized) and matches the monolithic run."""
    from equipoise import SpringMassDamper, assemble, planar_chain, simulate
    from equipoise.coupling import cosimulate
    from equipoise.coupling import parse_scheme

    system = assemble(planar_chain([1.2, 0.9], [1.2, 0.8]), [SpringMassDamper("my-smd", "tip2", mass=0.2, k=1000, c=30)])
    x0 = system.initial_state([-0.7, 0.0])
    res = cosimulate(system, x0, t_end=0.2, dt=1e-3, scheme=parse_scheme("implicit"))
    ref = simulate(system, x0, t_end=0.2, dt=1e-3, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(res.trajectory["theta1"] - ref["theta1"])) < 1e-8  # implicit at 1 ms: ~1e-10 here


def test_repeated_calls_reuse_the_compiled_functions():
    """A second call (scheme by name, no partition=) builds nothing: the partition and its Functions are kept
    per system, and equal schemes share them; the outputs come from compiled column loops, not the VM."""
    c = get_case("two-link-smd", "intermediate")
    part = Partition.of(c.system)
    assert Partition.of(c.system) is part
    first = cosimulate(c.system, c.x0, t_end=0.05, dt=1e-3, scheme="implicit")
    built = dict(part._functions)
    again = cosimulate(c.system, c.x0, t_end=0.05, dt=1e-3, scheme="implicit")
    assert part._functions.keys() == built.keys()
    assert all(part._functions[k] is built[k] for k in built)
    np.testing.assert_array_equal(first.trajectory["theta1"], again.trajectory["theta1"])
    # the compiled output columns: the accelerations of the assembled system at the same states (the
    # implicit scheme solves the loop, so they agree with the monolithic outputs)
    tr = again.trajectory
    names = c.system.coordinate_names
    X = np.vstack([tr[n] for n in names] + [tr[f"{n}_dot"] for n in names])
    A = np.asarray(SystemFunctions.of(c.system).outputs.map(X.shape[1])(X, np.zeros((2, X.shape[1])))[0])
    for i, n in enumerate(names):
        np.testing.assert_allclose(tr[f"{n}_ddot"], A[i], rtol=0, atol=1e-6 * (1 + np.max(np.abs(A[i]))))
def test_wrench_scale_comes_from_the_run_in_a_gravity_free_case_starting_unloaded():
    """No gravity, at rest, spring at its rest length, a torque rising from zero: the initial wrench
    and the weight term are both zero, so the residual check must measure against the wrench
    actually exchanged (it used a scale of 1e-300 and called a healthy run diverged at its first step)."""
    import equipoise as eq
    from equipoise.coupling.interface import Partition
    from equipoise.coupling.master import _wrench_scale

    arm = eq.planar_chain([1.0], [1.0], gravity=(0.0, 0.0, 0.0))
    system = eq.assemble(arm, [eq.SpringMassDamper("smd", "tip1", mass=0.2, k=1000.0, c=1.0)])
    res = eq.cosimulate(system, np.zeros(4), t_end=0.5, dt=1e-3, scheme="zoh", tau=lambda t: [np.sin(5 * t)])
    F = np.abs(res.trajectory["smd.Fx"]) + np.abs(res.trajectory["smd.Fy"])
    assert F.max() > 0.05 and res.trajectory.meta["coupling"]["interface_residual"]["max"] < 0.1 * F.max()
    part = Partition(system)
    scale, what = _wrench_scale(part, np.zeros(6), np.array([0.0, 0.1, 0.2, 0.3]))
    assert scale == pytest.approx(0.15) and what == "the median exchanged wrench"
