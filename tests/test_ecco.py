"""Energy-conserving step control (ECCO) and multirate stepping, against independent computations.

* The power each side integrates through its bond matches that side's own energy theorem
  (its energy change plus its dissipation minus its input work, from the model's energy
  functions), and the two views' sum is the run's energy balance error.
* A bond that carries no power (the arm hanging at rest) has an exactly zero residual, and the
  controller then grows the step to its bound.
* ECCO holds the energy residual near its tolerance and converges to the monolithic reference
  as the tolerance tightens; pinned to one step it is the fixed-step run.
* Multirate: the equipment's error falls at the order of its RK4 sub-steps inside a macro step,
  and a stiff item gets within reach at a macro step its single step cannot resolve.
"""

import casadi as ca
import numpy as np
import pytest

from equipoise import simulate
from equipoise.cases import get_case
from equipoise.cases.oscillator import two_mass_oscillator
from equipoise.coupling import Partition, SubsystemMethod, cosimulate
from equipoise.coupling.ecco import ECCO, resolve_step_control
from equipoise.dynamics import kernel as Kern
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics
from equipoise.errors import InputError
from equipoise.results.compare import compare, fit_order
from equipoise.studies.cosim import smd_variant

T = 0.5


def _ref(system, x0, dt, t_end=T):
    return simulate(system, x0, t_end=t_end, dt=dt, rtol=1e-13, atol=1e-15)


@pytest.fixture(scope="module")
def arm():
    c = get_case("two-link-smd", "intermediate")
    return c.system, c.x0


def _packed_run(system, x0, H, t_end=T):
    """The packed states of a fixed-step implicit run on a power partition (z columns)."""
    from equipoise.coupling.master import initial_exchange
    from equipoise.coupling.labels import resolve_scheme

    part, sch = Partition(system, power=True), resolve_scheme("implicit")
    z0 = sch.initial_state(part, x0, *initial_exchange(part, x0, np.zeros(system.primary.nq)))
    n = int(round(t_end / H))
    Zb, _ = sch.startup_block(part, 3)(z0, np.zeros(3 * 3 * system.primary.nq), H)
    Z = np.asarray(sch.macro_step(part).mapaccum(n - 3)(np.asarray(Zb)[:, -1], np.zeros(3 * system.primary.nq), H)[0])
    return part, sch, np.c_[z0, np.asarray(Zb), Z]


def _theorems(system, x0, H):
    """``(e_p, body, e_e, item)``: each side's integrated bond energy and its own energy theorem's value."""
    part, sch, Z = _packed_run(system, x0, H)
    e_p, e_e = part.coupling_energies(Z[:part.n_plant])
    m, model = part.m, system.primary
    q, v = ca.SX.sym("q", m), ca.SX.sym("v", m)
    E_p = ca.Function("E", [q, v], [Kern.kinetic_energy(model, q, v) + Kern.potential_energy(model, q)])
    body = np.array([float(E_p(Z[:m, j], Z[m:2 * m, j])) for j in range(Z.shape[1])])
    body += Z[part.wp_slice.start] - Z[part.wp_slice.start + 1] - body[0]  # + dissipated − input work
    (s_e, j_diss), = part.item_slices
    _, W, K = sch.unpack(part, Z)
    it = part.items[0]
    xe, kv = ca.SX.sym("x", it.nx), ca.SX.sym("K", KIN_SIZE)
    E_e = ca.Function("Ee", [xe, kv], [it.equipment.energy(xe, AttachmentKinematics.from_vector(kv),
                                                            gravity=it.gravity)])
    item = np.array([float(E_e(Z[s_e, j], K[:, j])) for j in range(Z.shape[1])]) + Z[j_diss]
    return e_p, body, e_e, item - item[0]


def test_each_sides_bond_energy_is_its_own_energy_theorem(arm):
    """The body's view is exact to its RK4 error; the item's up to its input's own inconsistency (its velocity
    and acceleration records are interpolated apart), which vanishes with the macro step."""
    system, x0 = arm
    e_p, body, e_e, item = _theorems(system, x0, 1e-3)
    assert np.max(np.abs(e_p)) > 0.1  # the bond carries energy here (J)
    np.testing.assert_allclose(e_p, body, rtol=0, atol=1e-10)
    gap = np.max(np.abs(e_e - item))
    assert gap < 1e-3 * np.max(np.abs(e_e))
    e_p2, body2, e_e2, item2 = _theorems(system, x0, 5e-4)
    assert np.max(np.abs(e_e2 - item2)) < gap / 6  # second order or better in H


def test_energy_residual_measures_the_coupling_error(arm):
    """Per step, the residual of the lagged zoh loop falls as H² (its local error); solving the loop
    (implicit) makes it orders of magnitude smaller."""
    system, x0 = arm
    part = Partition(system, power=True)
    res = {(s, H): np.max(np.abs(cosimulate(system, x0, t_end=T, dt=H, scheme=s, partition=part)
                                 .steps["energy_residual"]))
           for s in ("zoh-gauss-seidel", "implicit") for H in (2e-3, 1e-3)}
    assert 3.2 < res["zoh-gauss-seidel", 2e-3] / res["zoh-gauss-seidel", 1e-3] < 5.0
    assert res["implicit", 1e-3] < 1e-3 * res["zoh-gauss-seidel", 1e-3]


def test_power_partition_leaves_the_fixed_step_run_unchanged(arm):
    system, x0 = arm
    a = cosimulate(system, x0, t_end=T, dt=1e-3)
    b = cosimulate(system, x0, t_end=T, dt=1e-3, partition=Partition(system, power=True))
    np.testing.assert_allclose(b.trajectory["theta2"], a.trajectory["theta2"], rtol=0, atol=1e-14)
    assert "energy_residual" not in a.steps


def test_a_bond_without_power_has_zero_residual_and_the_step_grows():
    c = get_case("two-link-smd", "vertical")  # the arm hangs at rest: the site does not move
    run = cosimulate(c.system, c.x0, t_end=T, dt=1e-3, step_control=ECCO(dt_max=4e-3))
    s = run.steps
    assert np.max(np.abs(s["energy_residual"])) < 1e-30  # round-off of a twist that is zero to 1e-16
    assert np.max(s["macro_step"]) == pytest.approx(4e-3)
    assert np.sum(s["macro_step"] > 3.9e-3) > 100
    assert s.time[-1] == T


def test_ecco_meets_its_tolerance_and_converges_to_the_reference(arm):
    system, x0 = arm
    ref = _ref(system, x0, 1e-3, t_end=1.0)
    errors, steps = [], []
    for rtol in (1e-5, 1e-6, 1e-7):
        run = cosimulate(system, x0, t_end=1.0, dt=1e-3, step_control=ECCO(rtol=rtol, atol=1e-12))
        ratio = run.steps["energy_residual_ratio"][1:]
        assert np.median(ratio) < 1.0 and np.quantile(ratio, 0.9) < 2.0, rtol  # the controller holds it
        errors.append(compare(run.trajectory, ref, ["theta1", "theta2"]).max_abs_error())
        steps.append(len(run.steps) - 1)
        H = run.steps["macro_step"][1:]
        assert H.max() / H.min() > 2  # the step does adapt
    assert steps[0] < steps[1] < steps[2]
    assert errors[0] > 5 * errors[1] > 25 * errors[2]
    assert errors[2] < 1e-7


def test_the_papers_step_scale_also_converges(arm):
    """``scale="step"`` (rtol relative to the energy through the bond over the step, the paper's)."""
    system, x0 = arm
    ref = _ref(system, x0, 1e-3)
    err = [compare(cosimulate(system, x0, t_end=T, dt=1e-4, step_control=ECCO(rtol=r, atol=1e-12, scale="step"))
                   .trajectory, ref, ["theta1", "theta2"]).max_abs_error() for r in (1e-5, 1e-7)]
    assert err[1] < err[0] / 10 and err[1] < 1e-7


def test_ecco_pinned_to_one_step_is_the_fixed_step_run(arm):
    system, x0 = arm
    fixed = cosimulate(system, x0, t_end=T, dt=2e-3)
    pinned = cosimulate(system, x0, t_end=T, dt=2e-3, step_control=ECCO(dt_min=2e-3, dt_max=2e-3))
    np.testing.assert_allclose(pinned.steps.time, fixed.steps.time, atol=1e-12)
    np.testing.assert_allclose(pinned.trajectory["theta1"], fixed.trajectory["theta1"], rtol=0, atol=1e-12)


def test_steps_that_miss_the_tolerance_at_the_floor_are_counted(arm):
    """No step is redone: a tolerance the floor cannot meet leaves steps over it, and the run says how many."""
    system, x0 = arm
    run = cosimulate(system, x0, t_end=T, dt=1e-3, step_control=ECCO(rtol=1e-12, atol=1e-16, dt_min=1e-3))
    over = run.trajectory.meta["solver"]["over_tolerance"]
    ratio = np.asarray(run.steps["energy_residual_ratio"])[1:]
    assert over["steps"] == int(np.sum(ratio > 1)) > 0 and over["max_ratio"] == pytest.approx(ratio.max())
    loose = cosimulate(system, x0, t_end=T, dt=1e-3, step_control=ECCO(rtol=1e-3, atol=1e-9))
    assert loose.trajectory.meta["solver"]["over_tolerance"]["steps"] < over["steps"]


def test_ecco_on_a_fixed_output_grid(arm):
    system, x0 = arm
    ref = _ref(system, x0, 1e-2)
    run = cosimulate(system, x0, t_end=T, dt=1e-3, step_control=ECCO(rtol=1e-5, atol=1e-12, output_dt=1e-2))
    np.testing.assert_allclose(run.trajectory.time, np.linspace(0, T, 51), atol=1e-14)
    assert compare(run.trajectory, ref, ["theta1", "theta2", "smd.r"]).max_abs_error() < 1e-5
    assert len(run.steps) != len(run.trajectory)  # coupling.csv stays at the macro steps
    assert "Hermite" in run.trajectory.meta["solver"]["output"]


def test_ecco_bad_input():
    system, x0 = two_mass_oscillator()
    with pytest.raises(InputError, match="constant tau"):
        cosimulate(system, x0, t_end=T, dt=1e-3, step_control="ecco", tau=lambda t: [np.sin(t)])
    with pytest.raises(InputError, match="rtol"):
        ECCO(rtol=-1.0)
    with pytest.raises(InputError, match="scale"):
        ECCO(scale="energy")
    with pytest.raises(InputError, match="dt_max"):
        cosimulate(system, x0, t_end=T, dt=1e-3, step_control="ecco", equipment=SubsystemMethod(dt=1e-4))
    with pytest.raises(InputError, match="dt_min"):
        ECCO(dt_min=1.0, dt_max=0.1).bounds(1e-3)
    with pytest.raises(InputError, match="step_control"):
        resolve_step_control("adaptive")
    assert resolve_step_control("ecco") == ECCO()


def test_ecco_on_the_two_mass_oscillator():
    system, x0 = two_mass_oscillator()
    ref = _ref(system, x0, 1e-4)  # fine: its interpolation onto the run's times stays below 1e-9 m
    err = [compare(cosimulate(system, x0, t_end=T, dt=1e-4, step_control=ECCO(rtol=rtol, atol=1e-12)).trajectory,
                   ref, ["x1", "m2.r"]).max_abs_error() for rtol in (1e-4, 1e-6)]
    assert err[1] < err[0] / 5 and err[1] < 3e-5


@pytest.mark.parametrize("scheme", ["implicit", "zoh-gauss-seidel"])
def test_multirate_converges_with_the_equipments_order(scheme):
    c = get_case("two-link-smd", "vertical")  # θ is exact: the error is the item's own stepper
    ref = _ref(c.system, c.x0, 1e-2)
    ks = (1, 2, 4)
    errs = [compare(cosimulate(c.system, c.x0, t_end=T, dt=1e-2, scheme=scheme,
                               equipment=SubsystemMethod(substeps=k)).trajectory, ref, ["smd.r"]).max_abs_error()
            for k in ks]
    assert 3.6 < fit_order([1.0 / k for k in ks], errs) < 4.8


def test_multirate_own_dt_is_its_substeps(arm):
    system, x0 = arm
    a = cosimulate(system, x0, t_end=T, dt=2e-3, equipment=SubsystemMethod(substeps=4))
    b = cosimulate(system, x0, t_end=T, dt=2e-3, equipment=SubsystemMethod(dt=5e-4))
    assert b.trajectory.meta["solver"]["equipment"]["substeps"] == 4
    np.testing.assert_array_equal(a.trajectory["smd.r"], b.trajectory["smd.r"])
    with pytest.raises(ValueError, match="not both"):
        SubsystemMethod(substeps=2, dt=1e-3)


def test_multirate_resolves_a_stiff_item_inside_the_macro_step():
    s = smd_variant(mass=0.2, k=1e5)
    x0 = s.initial_state([-np.pi / 4, 0.0])
    ref = _ref(s, x0, 2e-3)
    err = {k: compare(cosimulate(s, x0, t_end=T, dt=2e-3, equipment=SubsystemMethod(substeps=k)).trajectory, ref,
                      ["theta1", "theta2", "smd.r"]).max_abs_error() for k in (1, 4)}
    assert err[1] > 1e-6 > 1e-7 > err[4]


def test_ecco_divergence_raises_the_typed_error(arm):
    from equipoise.coupling import CouplingDivergedError

    system, x0 = arm  # extrapolation's lagged loop cannot hold the thesis's added mass (0.83 > 1/3)
    with pytest.raises(CouplingDivergedError, match="added-mass ratio"):
        cosimulate(system, x0, t_end=T, dt=1e-3, scheme="extrapolate1", step_control="ecco")
