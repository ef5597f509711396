"""Sensitivities of a predicted optimum to design parameters, against central finite differences of re-solves."""

from dataclasses import replace

import numpy as np
import pytest

from equipoise.design.api import design_sensitivities
from equipoise.design.parameters import resolve
from equipoise.design.sensitivity import classify, sensitivities
from equipoise.errors import InputError, SensitivityError
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.solve import predict
from equipoise.prediction.tasks import lift_problem
from equipoise.sweeps.variants import with_parameters
from equipoise.system.assembly import assemble

TR = HermiteSimpson(20)
NAMES = ["smd.mass", "smd.k", "smd.c", "smd.r0", "smd.site_x"]


def _moved(system, name, value):
    """``system`` rebuilt with parameter ``name`` at ``value`` (numbers, no symbols: the independent side)."""
    item, _, q = name.partition(".")
    if q.startswith("site_"):
        ax = "xyz".index(q[-1])
        site = next(e.site for e in system.equipment if e.name == item)
        prim = system.primary
        sites = tuple(replace(s, p_BS=np.where(np.arange(3) == ax, value, s.p_BS)) if s.name == site else s
                      for s in prim.sites)
        return assemble(replace(prim, sites=sites), system.equipment)
    if q[:2] in ("k_", "c_") and q[2:] in "xyz":  # one axis of a per-axis spring-damper
        items = []
        for e in system.equipment:
            if e.name == item:
                kw = e.parameters()
                arr = list(kw[q[0]])
                arr["xyz".index(q[2])] = value
                e = type(e)(e.name, e.site, **{**kw, q[0]: arr})
            items.append(e)
        return assemble(system.primary, items)
    return with_parameters(system, {name: value})


def _central(problem, name, value, h, start):
    out = []
    for sgn in (1, -1):
        r = predict(replace(problem, system=_moved(problem.system, name, value + sgn * h)), transcription=TR,
                    guess=start)
        out.append(r)
    return (out[0].objective - out[1].objective) / (2 * h), (out[0].w - out[1].w) / (2 * h)


@pytest.fixture(scope="module")
def lift():
    problem = lift_problem()
    start = predict(problem, transcription=TR)
    return problem, start, design_sensitivities(problem, NAMES, transcription=TR, start=start)


@pytest.mark.parametrize("name", NAMES)
def test_sensitivities_of_the_lift_match_central_differences_of_full_re_solves(lift, name):
    problem, start, s = lift
    i = NAMES.index(name)
    value = s.params[i].nominal
    dJ_fd, dw_fd = _central(problem, name, value, 1e-4 * max(1.0, abs(value)), start)
    assert s.dJ[name] == pytest.approx(dJ_fd, rel=1e-5)
    dw = s.raw.dw[:, i]
    assert np.max(np.abs(dw - dw_fd)) <= 1e-5 * np.max(np.abs(dw_fd))
    assert s.one_sided[name] == ""


def test_the_envelope_derivative_equals_the_chain_rule_through_the_trajectory(lift):
    s = lift[2]
    assert np.allclose(s.raw.dJ, s.raw.dJ_direct, rtol=1e-8, atol=1e-10)
    assert s.raw.residual < 1e-8
    assert s.raw.active.strict


def test_joint_and_torque_rates_are_reported_per_coordinate(lift):
    s = lift[2]
    coords = lift[0].coordinates
    assert set(s.dq["smd.mass"]) == set(coords) == set(s.dtau["smd.mass"])
    assert s.dq["smd.mass"][coords[0]].shape == s.times.shape
    # the ends are prescribed: the optimal angles there do not move with the design
    assert abs(s.dq["smd.mass"][coords[0]][0]) < 1e-12 and abs(s.dq["smd.mass"][coords[0]][-1]) < 1e-12
    row = s.rows()[0]
    assert row["parameter"] == "smd.mass" and row["max_abs_dtau_" + coords[0] + "_dp"] > 0


def test_inactive_torque_limits_keep_tiny_multipliers_that_must_not_count_as_active():
    # generous torque limits: never reached, yet the interior point leaves ~1e-9 multipliers on them
    base = lift_problem()
    problem = replace(base, torque_limits={c: 400.0 for c in base.coordinates})
    start = predict(problem, transcription=TR)
    s = design_sensitivities(problem, ["smd.mass"], transcription=TR, start=start)
    sol, nlp = s.solve, s.nlp
    finite = np.isfinite(nlp.ubx)
    assert finite.any() and np.all(np.abs(sol.lam_x[finite]) < 1e-6) and np.any(sol.lam_x[finite] != 0)
    assert not np.any(s.raw.active.x)  # no bound active
    dJ_fd, dw_fd = _central(problem, "smd.mass", 0.2, 1e-4, start)
    assert s.dJ["smd.mass"] == pytest.approx(dJ_fd, rel=1e-5)
    assert np.max(np.abs(s.raw.dw[:, 0] - dw_fd)) <= 1e-5 * np.max(np.abs(dw_fd))
    # the multiplier-only rule (any nonzero multiplier of the bound's sign is active) pins the torques
    # (every torque at every node held): no motion is left to move, the KKT system is singular
    with pytest.raises(SensitivityError, match="singular"):
        sensitivities(nlp, sol.w, sol.theta, sol.lam_g, sol.lam_x, active_tol=np.inf, lam_tol=0.0)


def test_classify_separates_strict_weak_and_inactive_rows():
    val = np.array([0.0, 1.0, 1.0, 0.5, 2.0])
    lo = np.array([0.0, 0.0, 0.0, 0.0, 2.0])
    hi = np.array([0.0, 1.0, 1.0, 1.0, 2.0])
    lam = np.array([3.0, 2.0, 1e-12, 5e-9, -1.0])
    side, weak = classify(val, lo, hi, lam)
    assert side.tolist() == [1, 1, 0, 0, 1]  # equality, active upper, weak, inactive, equality
    assert weak.tolist() == [2]


def test_an_unknown_parameter_is_one_input_error_naming_it():
    problem = lift_problem()
    with pytest.raises(InputError, match=r"parameters\[1\].*no design parameter 'stiffness'"):
        resolve(problem.system, ["smd.mass", "smd.stiffness"])
    with pytest.raises(InputError, match=r"parameters\[0\].*no equipment 'pack'"):
        resolve(problem.system, ["pack.mass"])
    with pytest.raises(InputError, match="named twice"):
        resolve(problem.system, ["smd.k", "smd.k"])


def test_sensitivities_on_a_three_link_chain_match_central_differences():
    from equipoise.prediction.tasks import chain_lift_problem

    tr = HermiteSimpson(12)
    problem = chain_lift_problem(3)
    start = predict(problem, transcription=tr)
    names = ["smd.mass", "smd.k", "smd.site_x"]
    s = design_sensitivities(problem, names, transcription=tr, start=start)
    for i, name in enumerate(names):
        value = s.params[i].nominal
        h = 1e-4 * max(1.0, abs(value))
        r = [predict(replace(problem, system=_moved(problem.system, name, value + sg * h)), transcription=tr,
                     guess=start) for sg in (1, -1)]
        assert s.dJ[name] == pytest.approx((r[0].objective - r[1].objective) / (2 * h), rel=1e-5)
        dw_fd = (r[0].w - r[1].w) / (2 * h)
        assert np.max(np.abs(s.raw.dw[:, i] - dw_fd)) <= 1e-5 * np.max(np.abs(dw_fd))


def test_a_weakly_active_joint_limit_gives_a_one_sided_derivative_valid_on_its_side():
    # a lower joint limit placed exactly at the unconstrained optimum's lowest theta1: at its bound, multiplier ~0
    base, names = lift_problem(), ["smd.mass", "smd.k"]
    start = predict(base, transcription=TR)
    s0 = design_sensitivities(base, ["smd.mass"], transcription=TR, start=start)
    lowest = float(np.min(s0.nlp.form.samples(s0.solve.w)[0]))
    problem = replace(base, joint_limits={"theta1": (lowest, np.pi)})
    start = predict(problem, transcription=TR, guess=start)
    s = design_sensitivities(problem, names, transcription=TR, start=start)
    assert s.raw.active.weak_x.size == 1 and not s.raw.active.strict
    # a heavier mass swings theta1 lower (into the limit), a stiffer spring lifts it
    assert s.one_sided == {"smd.mass": "-", "smd.k": "+"}
    for i, name in enumerate(names):
        value = s.params[i].nominal
        sign = 1 if s.one_sided[name] == "+" else -1
        h = sign * 1e-3 * max(1.0, value)
        # re-solves at h, 2h, 3h on the side where the limit is left, extrapolated to 0 (second order): at the
        # degenerate point itself the interior point's solution is off by about the root of its barrier parameter
        r = [predict(replace(problem, system=_moved(problem.system, name, value + k * h)), transcription=TR,
                     guess=start) for k in (1, 2, 3)]
        dJ = (-2.5 * r[0].objective + 4 * r[1].objective - 1.5 * r[2].objective) / h
        dw = (-2.5 * r[0].w + 4 * r[1].w - 1.5 * r[2].w) / h
        assert s.dJ[name] == pytest.approx(dJ, rel=1e-5)
        if name == "smd.mass":  # (k moves theta1 by 1e-6 rad per N/m: the re-solves stay too near the limit)
            assert np.max(np.abs(s.raw.dw[:, i] - dw)) <= 1e-4 * np.max(np.abs(dw))



@pytest.mark.slow
def test_sensitivities_of_a_sagittal_human_leaning_with_a_backpack_match_central_differences():
    from equipoise.cases.human_stand import human_stand
    from equipoise.prediction.objectives import Effort
    from equipoise.prediction.problem import PredictionProblem, StateTarget

    system, _, _ = human_stand(backpack=True)  # 8 joints, the backpack on a 2D spring-damper
    rest = {c: 0.0 for c in system.primary.coordinate_names}
    problem = PredictionProblem(system, 1.0, (Effort(),), initial=StateTarget(0.0, rest, rest),
                                waypoints=(StateTarget(0.5, {"hip": 0.5}),), final=StateTarget(1.0, rest, rest),
                                equipment_initial="equilibrium", name="lean forward and back")
    tr = HermiteSimpson(10)
    start = predict(problem, transcription=tr)
    names = ["backpack.mass", "backpack.k_x", "backpack.c_y", "backpack.site_x"]
    s = design_sensitivities(problem, names, transcription=tr, start=start)
    for i, name in enumerate(names):
        value = s.params[i].nominal
        h = 1e-4 * max(1.0, abs(value))
        r = [predict(replace(problem, system=_moved(system, name, value + sg * h)), transcription=tr, guess=start)
             for sg in (1, -1)]
        assert s.dJ[name] == pytest.approx((r[0].objective - r[1].objective) / (2 * h), rel=1e-5)
        dw_fd = (r[0].w - r[1].w) / (2 * h)
        assert np.max(np.abs(s.raw.dw[:, i] - dw_fd)) <= 1e-5 * np.max(np.abs(dw_fd))


def test_a_carried_box_mass_and_grip_point_are_design_parameters_too():
    from equipoise.equipment.types import RigidPayload

    base = lift_problem()
    system = assemble(base.system.primary, [RigidPayload("box", "tip2", mass=1.5, com=(0.05, 0.0, 0.0))])
    problem = replace(base, system=system, equipment_initial="default")
    start = predict(problem, transcription=TR)
    names = ["box.mass", "box.site_x"]
    s = design_sensitivities(problem, names, transcription=TR, start=start)
    for i, name in enumerate(names):
        value = s.params[i].nominal
        dJ_fd, dw_fd = _central(problem, name, value, 1e-4 * max(1.0, value), start)
        assert s.dJ[name] == pytest.approx(dJ_fd, rel=1e-5)
        assert np.max(np.abs(s.raw.dw[:, i] - dw_fd)) <= 1e-5 * np.max(np.abs(dw_fd))


def test_the_duration_sensitivity_matches_central_differences_of_re_solves_over_the_horizon(lift):
    from equipoise.design.duration import _with_horizon

    problem, start, _ = lift
    s = design_sensitivities(problem, ["smd.mass", "duration"], transcription=TR, start=start)
    T, h = problem.horizon, 1e-4
    r = [predict(_with_horizon(problem, T + sg * h), transcription=TR, guess=start) for sg in (1, -1)]
    assert s.dJ["duration"] == pytest.approx((r[0].objective - r[1].objective) / (2 * h), rel=1e-5)
    dw_fd = (r[0].w - r[1].w) / (2 * h)
    assert np.max(np.abs(s.raw.dw[:, 1] - dw_fd)) <= 1e-5 * np.max(np.abs(dw_fd))
    assert s.dJ["duration"] < 0 and s.params[1].unit == "s"
    # the angles at t/T fixed: the ends are prescribed, so they do not move
    assert abs(s.dq["duration"]["theta1"][0]) < 1e-9 and abs(s.dq["duration"]["theta1"][-1]) < 1e-9
    assert s.dJ["smd.mass"] == pytest.approx(lift[2].dJ["smd.mass"], rel=1e-12)


def test_the_kkt_solve_equals_casadis_own_parametric_sensitivity_of_the_solver():
    # the peer: CasADi differentiates the IPOPT solver Function itself; min_lam drops the tiny multipliers
    # of inactive bounds (without it CasADi's sensitivity of this torque-limited lift fails: see the test above)
    import casadi as ca

    base = lift_problem()
    problem = replace(base, torque_limits={c: 400.0 for c in base.coordinates})
    s = design_sensitivities(problem, ["smd.mass"], transcription=TR, start=predict(problem, transcription=TR))
    d = s.nlp
    w, th = ca.MX.sym("w", d.nw), ca.MX.sym("theta", 1)
    w0, p0, f0, g0 = d.fixed.expressions
    f, g = ca.Function("fg", [w0, p0], [f0, g0])(w, d.p_struct(th))
    solver = ca.nlpsol("peer", "ipopt", {"x": w, "p": th, "f": f, "g": ca.vertcat(g, d._h(w, th))},
                       {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-10,
                        "min_lam": 1e-6})
    p = ca.MX.sym("p", 1)
    out = solver(x0=s.solve.w, p=p, lbx=d.lbx, ubx=d.ubx, lbg=d.lbg, ubg=d.ubg)
    dx, df = ca.Function("d", [p], [ca.jacobian(out["x"], p), ca.jacobian(out["f"], p)])(0.2)
    assert float(df) == pytest.approx(s.dJ["smd.mass"], rel=1e-9)
    dx = np.asarray(dx, float).ravel()
    assert np.max(np.abs(dx - s.raw.dw[:, 0])) <= 1e-8 * np.max(np.abs(dx))
