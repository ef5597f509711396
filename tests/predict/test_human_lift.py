"""Ground contact in prediction and the human box lift: physics checked against Pinocchio and closed forms."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from equipoise.errors import InvalidProblemError
from equipoise.model.human import human
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.constraints import SitePosition
from equipoise.prediction.contact import GroundContact, foot_support, ground_reaction
from equipoise.prediction.human_tasks import (BOX_END, BOX_START, box_lift_problem, lift_system, predict_lift,
                                              strategy_guess, strategy_of, with_ground_reaction)
from equipoise.prediction.objectives import Effort
from equipoise.prediction.problem import PredictionProblem, StateTarget
from equipoise.prediction.solve import predict
from equipoise.system.assembly import assemble

G = 9.81
POSE = {"ankle": 0.1, "knee": 0.5, "hip": 0.7, "lumbar": 0.2, "shoulder": 0.4, "elbow": 0.6}


def _held(system):
    """A quasi-static hold at POSE: every body coordinate still, the equipment at its static equilibrium."""
    from equipoise.prediction.equilibrium import static_equilibrium
    from equipoise.results.trajectory import Trajectory

    names = system.primary.coordinate_names
    q = [POSE.get(c, 0.0) for c in names]
    eq = static_equilibrium(system, q)
    t = np.linspace(0.0, 0.4, 5)
    cols = {}
    for c, x in zip(names, q):
        cols[c], cols[c + "_dot"], cols[c + "_ddot"] = np.full(5, x), np.zeros(5), np.zeros(5)
    for e in system.equipment:
        sl = system.equipment_slice(e.name)
        for i, c in enumerate(system.coordinate_names[sl]):
            cols[c], cols[c + "_dot"], cols[c + "_ddot"] = np.full(5, eq[e.name][i]), np.zeros(5), np.zeros(5)
    return Trajectory(t, cols, {})


def _total_mass(system) -> float:
    return sum(b.inertial.mass for b in system.model.bodies)


def test_quasi_static_hold_ground_reaction_is_the_weight():
    """Body, box and a sprung backpack held still: the vertical reaction integrates to the weight (1e-6)."""
    system = lift_system(equipment="backpack")
    traj = with_ground_reaction(system, _held(system))
    t, Fy = traj.time, traj["ground.Fy"]
    mean = np.sum(0.5 * (Fy[1:] + Fy[:-1]) * np.diff(t)) / (t[-1] - t[0])
    W = _total_mass(system) * G
    assert abs(mean - W) <= 1e-6 * W and np.max(np.abs(traj["ground.Fx"])) <= 1e-9 * W
    x_h, x_t, _ = foot_support(system.primary)
    assert np.all((traj["ground.cop_x"] > x_h) & (traj["ground.cop_x"] < x_t))


def test_zero_speed_no_box_gives_pinocchio_gravity_torques():
    """The lift's body alone, still: inverse dynamics (what the NLP's torque rows impose) are Pinocchio's
    static gravity torques, and the base force carries the whole weight."""
    pin = pytest.importorskip("pinocchio")
    from equipoise.dynamics import kernel as K
    from equipoise.export.pinocchio import to_pinocchio

    system = lift_system(equipment="none", box_kg=0.0)
    ex = to_pinocchio(system.model)
    q = np.array([POSE.get(c, 0.0) for c in system.coordinate_names])
    g = ex.v_from_pin(pin.computeGeneralizedGravity(ex.model, ex.model.createData(), ex.q_to_pin(q)))
    z = ca.DM.zeros(q.size)
    tau, f = K.rnea(system.model, ca.DM(q), z, z, return_base_force=True)
    assert np.max(np.abs(np.asarray(tau).ravel() - g)) <= 1e-9 * np.max(np.abs(g))
    assert abs(float(f[4]) - _total_mass(system) * G) <= 1e-9 * _total_mass(system) * G


@pytest.fixture(scope="module")
def lift():
    """The box lift with the backpack on a coarse grid, from the squat start."""
    pr = box_lift_problem(lift_system(equipment="backpack"))
    return pr, predict(pr, transcription=HermiteSimpson(10), guess=strategy_guess(pr, "squat"))


def test_lift_meets_its_task_and_its_contact(lift):
    pr, r = lift
    traj = with_ground_reaction(pr.system, r.trajectory)
    from equipoise.dynamics import kernel as K

    names = pr.system.primary.coordinate_names
    for i, (x, y) in ((0, BOX_START), (-1, BOX_END)):
        q = ca.DM([traj[c][i] for c in names])
        p = np.asarray(ca.DM(K.site_kinematics(pr.system.primary, "hand", q).p_WS)).ravel()
        assert np.allclose(p[:2], [x, y], atol=1e-7)
    Fx, Fy = traj["ground.Fx"], traj["ground.Fy"]
    assert np.all(Fy > 0) and np.all(np.abs(Fx) <= 0.8 * Fy + 1e-6)
    # the rows hold at the samples; between them the interpolated motion may step out by a little
    x_h, x_t, _ = foot_support(pr.system.primary)
    cop = traj["ground.cop_x"]
    assert np.all((cop >= x_h - 5e-3) & (cop <= x_t + 5e-3))


def test_lift_torques_and_ground_reaction_match_pinocchio(lift):
    """Pinocchio's RNEA on the predicted motion of body, box and pack gives the predicted torques (1e-6
    relative), and its centre-of-mass acceleration gives the ground reaction force (Newton: F = m (a_c - g))."""
    pin = pytest.importorskip("pinocchio")
    from equipoise.export.pinocchio import to_pinocchio

    pr, r = lift
    system = pr.system
    ex = to_pinocchio(system.model)
    data = ex.model.createData()
    traj = r.trajectory
    grf = ground_reaction(system, traj)
    names = system.coordinate_names
    m = _total_mass(system)
    worst_tau, worst_f, scale = 0.0, 0.0, 0.0
    for k in range(0, traj.time.size, 3):
        q, v, a = (np.array([traj[c + s][k] for c in names]) for s in ("", "_dot", "_ddot"))
        tau_pin = ex.v_from_pin(pin.rnea(ex.model, data, ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(a)))
        # the pack's spring and damper are passive joint forces: its rows are zero in the prediction
        e = system.equipment[-1]
        sl = system.equipment_slice(e.name)
        passive = -(e.k * q[sl]) - (e.c * v[sl])
        tau_pred = np.r_[[traj[f"tau_{c}"][k] for c in pr.coordinates], passive]
        worst_tau = max(worst_tau, float(np.max(np.abs(tau_pin - tau_pred))))
        scale = max(scale, float(np.max(np.abs(tau_pin))))
        pin.centerOfMass(ex.model, data, ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(a))
        # Pinocchio's centre of mass leaves out the welded foot (the universe's), which does not accelerate
        F = data.mass[0] * np.asarray(data.acom[0]) - m * np.array(system.model.gravity)
        worst_f = max(worst_f, float(np.max(np.abs(F[:2] - [grf["Fx"][k], grf["Fy"][k]]))))
    assert worst_tau <= 1e-6 * scale
    assert worst_f <= 1e-6 * m * G


def test_both_strategies_are_reported():
    pr = box_lift_problem(lift_system(equipment="none"))
    sols = predict_lift(pr, transcription=HermiteSimpson(8))
    assert set(sols.results) == {"squat", "stoop"}
    assert sols.best in sols.results and sols.summary()["best"] == sols.best
    # one NLP, built once, solved from both starts: each result lists both
    assert [s.label for s in sols.result.starts] == ["squat", "stoop"]
    assert sols.results["squat"].build_time_s == sols.results["stoop"].build_time_s


def test_backpack_lift_default_converges_in_few_iterations():
    """The default solver (adaptive barrier) takes the stoop start with the pack to a minimum in well under the
    107 iterations the monotone one needs (47 observed; the squat start 42), and the best is a squat (56213.8 at
    20 intervals; both starts reach it)."""
    pr = box_lift_problem(lift_system(equipment="backpack"))
    sols = predict_lift(pr)
    its = {k: r.iterations for k, r in sols.results.items()}
    assert its["stoop"] < 80 and its["squat"] < 60, its
    assert strategy_of(sols.result.trajectory) == "squat"
    assert abs(sols.result.objective - 56213.82) <= 1e-4 * 56213.82


def test_ground_contact_refuses_a_body_not_on_its_feet():
    system = assemble(human(height=1.78, mass=75.0, sex="male", plane="sagittal", base="floating"), [])
    with pytest.raises(InvalidProblemError, match="constraints.ground"):
        PredictionProblem(system, 1.0, (Effort(),), path_constraints=(GroundContact(),))


def test_site_position_names_a_missing_site_and_a_time_off_the_grid():
    system = lift_system(equipment="none")
    with pytest.raises(InvalidProblemError, match="no body site 'nose'"):
        PredictionProblem(system, 1.0, (Effort(),), path_constraints=(SitePosition("nose", 0.0, {"y": 1.0}),))
    pr = PredictionProblem(system, 1.0, (Effort(),), initial=StateTarget(0.0, {"knee": 0.0}),
                           path_constraints=(SitePosition("hand", 0.123, {"y": 0.5}),))
    with pytest.raises(ValueError, match="not a sample time"):
        predict(pr, transcription=HermiteSimpson(4), explore=None)


def _local_replay_error(pr, r, N):
    """Largest one-interval error: the predicted torques simulated (CVODES) from each node to the next."""
    from equipoise.prediction.coupling import Simultaneous
    from equipoise.prediction.formulation import Formulation
    from equipoise.simulation.run import simulate
    from equipoise.system.signals import InputSignal

    form = Formulation(pr, HermiteSimpson(N), Simultaneous())
    ts, h = form.grid.times, form.grid.h
    q, v, _, tau = form.grid.unpack(r.w).at(ts)
    worst = 0.0
    for k in range(N):  # quadratic through node, midpoint, node: exactly the transcription's torques
        sig = InputSignal(ts[2 * k:2 * k + 3] - ts[2 * k], tau[:, 2 * k:2 * k + 3], interpolation="quadratic")
        sim = simulate(pr.system, np.r_[q[:, 2 * k], v[:, 2 * k]], t_end=h, dt=h / 2, tau=sig)
        end = np.array([sim[c][-1] for c in pr.system.coordinate_names])
        worst = max(worst, float(np.max(np.abs(end - q[:, 2 * k + 2]))))
    return worst


def test_replay_reproduces_the_motion_within_the_transcription_error(lift):
    """Open loop, a standing body is unstable, so the replay runs interval by interval: from each node, the
    predicted torques simulated forward reach the next node to Hermite–Simpson's local error, which falls at
    about h^5 (measured: 0.22 rad at 10 intervals, 4.4e-3 at 20, 1.8e-4 at 40)."""
    pr, r10 = lift
    r20 = predict(pr, transcription=HermiteSimpson(20), guess=r10.trajectory)
    e10, e20 = _local_replay_error(pr, r10, 10), _local_replay_error(pr, r20, 20)
    assert e20 < 1e-2 and e10 / e20 > 16


def test_prediction_with_only_a_rigid_payload_writes_its_load():
    """A rigid payload has no coordinates, yet it is coupled simultaneously: its wrench comes from the motion."""
    from equipoise.equipment.types import RigidPayload
    from equipoise.model.builders import planar_chain

    system = assemble(planar_chain([0.5, 0.5], [1.0, 1.0]), [RigidPayload("box", "tip2", mass=2.0)])
    names = system.primary.coordinate_names
    rest = {c: 0.0 for c in names}
    pr = PredictionProblem(system, 0.5, (Effort(),), initial=StateTarget(0.0, {c: 0.0 for c in names}, rest),
                           final=StateTarget(0.5, {c: 0.0 for c in names}, rest))
    traj = predict(pr, transcription=HermiteSimpson(4), explore=None).trajectory
    g = float(system.model.gravity[np.nonzero(system.model.gravity)[0][0]])
    assert np.allclose(traj["box.Fx"] if abs(system.model.gravity[0]) else traj["box.Fy"], 2.0 * g, rtol=1e-9)


def test_rest_start_is_refused_for_staggered_coupling():
    from equipoise.prediction.coupling import Staggered
    from equipoise.prediction.formulation import Formulation

    pr = box_lift_problem(lift_system(equipment="backpack"))
    with pytest.raises(ValueError, match="simultaneous"):
        Formulation(pr, HermiteSimpson(4), Staggered()).nlp


def test_problem_file_is_the_builtin_lift():
    """examples/predictions/human_lift.yaml builds the same NLP as box_lift_problem: same minimum."""
    from pathlib import Path

    from equipoise.prediction.spec import load_prediction

    root = Path(__file__).resolve().parents[2]
    spec = load_prediction(root / "examples" / "predictions" / "human_lift.yaml")
    built = box_lift_problem(lift_system(equipment="backpack"))
    tr = HermiteSimpson(8)
    a = predict(spec.problem, transcription=tr, guess=strategy_guess(spec.problem, "squat"))
    b = predict(built, transcription=tr, guess=strategy_guess(built, "squat"))
    assert abs(a.objective - b.objective) <= 1e-8 * b.objective
    assert len(spec.problem.path_constraints) == len(built.path_constraints)


def test_equipment_from_a_scenario_file_is_the_builtin_backpack():
    """--equipment FILE: the scenario's items (its box replacing the built-in one) give the built-in system."""
    from pathlib import Path

    from equipoise.cli.common import human_task_equipment

    root = Path(__file__).resolve().parents[2]
    items = human_task_equipment("human-lift", str(root / "examples" / "scenarios" / "human_lift_backpack.yaml"))
    a, b = lift_system(equipment=items), lift_system(equipment="backpack")
    assert [e.name for e in a.equipment] == [e.name for e in b.equipment] == ["box", "backpack"]
    z = ca.DM.zeros(a.nq)
    from equipoise.dynamics import kernel as K

    q = ca.DM(np.linspace(-0.3, 0.4, a.nq))
    assert np.allclose(np.asarray(K.inverse_dynamics(a.model, q, z, z)), np.asarray(K.inverse_dynamics(b.model, q, z, z)),
                       rtol=1e-12, atol=1e-12)


def test_predict_human_lift_cli_reports_both_starts(tmp_path):
    """``equipoise predict human-lift`` (both starts side by side) writes each start's outcome and the kept one."""
    import json

    from typer.testing import CliRunner

    from equipoise.cli import app

    out = tmp_path / "lift"
    r = CliRunner().invoke(app, ["predict", "human-lift", "--intervals", "6", "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert set(s["strategies"]) == {"squat", "stoop"} and s["kept_start"] in s["strategies"]
    assert all(v["status"] == "success" for v in s["strategies"].values())
    kept = s["strategies"][s["kept_start"]]["objective"]
    assert kept == min(v["objective"] for v in s["strategies"].values()) == s["objective"]
    assert [m["starts"] for m in s["local_minima"]] and s["local_minima"][0]["objective"] == kept
