"""The helmet head turn on the 3D body: the task met, neck torques against Pinocchio, the helmet's statics."""

import numpy as np
import pytest

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.human_tasks import HELMET_AHEAD, HELMET_KG, NECK, TURN_RAD, head_turn_problem, helmet_system
from equipoise.prediction.solve import predict


@pytest.fixture(scope="module")
def turn():
    pr = head_turn_problem(helmet_system(equipment="helmet-device"))
    return pr, predict(pr, transcription=HermiteSimpson(6), explore=None)


def test_head_turns_ninety_degrees_and_stops(turn):
    pr, r = turn
    tr = r.trajectory
    assert r.status == "success"
    assert abs(tr["neck_rotation"][-1] - TURN_RAD) < 1e-9 and abs(tr["neck_rotation_dot"][-1]) < 1e-9
    assert abs(tr["device.x_dot"][0]) < 1e-9 and abs(tr["device.x_ddot"][0]) < 1e-9  # the device starts at rest


def _rnea_against_prediction(pr, r, rows=()):
    """Pinocchio's rnea on the predicted motion of body, helmet and sprung device against the predicted torques
    (the device's rows: its spring and damper forces), every other sample: the worst difference overall and
    in ``rows``, and the largest torque."""
    pin = pytest.importorskip("pinocchio")
    from equipoise.export.pinocchio import to_pinocchio

    system, tr = pr.system, r.trajectory
    ex = to_pinocchio(system.model)
    data = ex.model.createData()
    dev = system.equipment[-1]
    sl = system.equipment_slice(dev.name)
    rows = list(rows)
    worst, scale, worst_rows = 0.0, 0.0, 0.0
    for k in range(0, tr.time.size, 2):
        q, v, a = (np.array([tr[c + s][k] for c in system.coordinate_names]) for s in ("", "_dot", "_ddot"))
        tau = ex.v_from_pin(pin.rnea(ex.model, data, ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(a)))
        expected = np.r_[[tr[f"tau_{c}"][k] for c in pr.coordinates], -dev.k * q[sl] - dev.c * v[sl]]
        worst, scale = max(worst, float(np.max(np.abs(tau - expected)))), max(scale, float(np.max(np.abs(tau))))
        if rows:
            worst_rows = max(worst_rows, float(np.max(np.abs(tau[rows] - expected[rows]))))
    return worst, worst_rows, scale


def test_neck_torques_match_pinocchio(turn):
    worst, _, scale = _rnea_against_prediction(*turn)
    assert worst <= 1e-6 * scale


def test_a_still_helmet_loads_the_neck_with_its_weight_times_its_lever():
    """At the standing pose, at rest, the helmet adds m g · 5 cm of flexion torque at the neck (1e-9)."""
    import casadi as ca

    from equipoise.dynamics import kernel as K

    torques = {}
    for eq in ("none", "helmet"):
        s = helmet_system(equipment=eq)
        z = ca.DM.zeros(s.nq)
        tau = np.asarray(K.inverse_dynamics(s.model, z, z, z)).ravel()
        torques[eq] = tau[s.primary.coordinate_names.index("neck_flexion")]
    g = 9.81
    # flexion is about -z: a load ahead of the joint (+x) pulls the head forward, a negative torque holds it
    assert abs(abs(torques["helmet"] - torques["none"]) - HELMET_KG * g * HELMET_AHEAD) < 1e-9


# -- the same turn on example-robot-data's 36-DOF human.urdf ------------------------------------------------------

def _urdf_or_skip():
    from equipoise.scenario.importer import shipped_human_urdf

    if shipped_human_urdf() is None:
        pytest.skip("human.urdf needs the humans extra (example-robot-data)")


@pytest.fixture(scope="module")
def urdf_turn():
    _urdf_or_skip()
    pr = head_turn_problem(helmet_system(equipment="helmet-device", body="human-urdf"))
    return pr, predict(pr, transcription=HermiteSimpson(6), explore=None)


def test_urdf_head_turns_ninety_degrees_about_the_cervical_axis(urdf_turn):
    pr, r = urdf_turn
    tr = r.trajectory
    assert pr.system.primary.nq == 36 and r.status == "success"
    assert abs(tr["middle_cervical_Y"][-1] - TURN_RAD) < 1e-9 and abs(tr["middle_cervical_Y_dot"][-1]) < 1e-9
    assert abs(tr["device.x_dot"][0]) < 1e-9 and abs(tr["device.x_ddot"][0]) < 1e-9
    assert all(f"tau_{c}" in tr for c in NECK["human-urdf"])


def test_urdf_neck_torques_match_pinocchio(urdf_turn):
    """Pinocchio's rnea on the predicted motion of the 36-DOF body, helmet and sprung device: the predicted
    torques (1e-6 relative), the device's rows its spring and damper forces."""
    pr, r = urdf_turn
    neck = [pr.coordinates.index(c) for c in NECK["human-urdf"]]
    worst, worst_neck, scale = _rnea_against_prediction(pr, r, neck)
    assert worst <= 1e-6 * scale and worst_neck <= 1e-6 * scale


def test_urdf_still_helmet_loads_the_neck_with_its_weight_times_its_lever():
    """Standing still, the helmet adds m g x of flexion torque, x its centre's distance ahead of the cervical
    joint: the head's own centre (1.5 cm behind the joint in human.urdf) plus 5 cm (1e-9)."""
    import casadi as ca

    from equipoise.dynamics import kernel as K

    _urdf_or_skip()
    torques = {}
    for eq in ("none", "helmet"):
        s = helmet_system(equipment=eq, body="human-urdf")
        z = ca.DM.zeros(s.nq)
        tau = np.asarray(K.inverse_dynamics(s.model, z, z, z)).ravel()
        torques[eq] = tau[s.primary.coordinate_names.index("middle_cervical_Z")]
    head = s.primary.bodies[s.primary.body_index("middle_head")].inertial
    lever = float(head.com[0]) + HELMET_AHEAD
    assert 0.02 < lever < 0.05  # the head's centre sits behind the joint: the helmet's lever is the shorter
    assert abs(abs(torques["helmet"] - torques["none"]) - HELMET_KG * 9.81 * lever) < 1e-9


def test_urdf_body_refuses_a_mass_and_a_body_it_does_not_know():
    with pytest.raises(ValueError, match="de Leva body only"):
        helmet_system(body="human-urdf", mass=60.0)
    with pytest.raises(ValueError, match="body must be one of"):
        helmet_system(body="robot")


def test_cli_body_option_refusals(tmp_path):
    """--body: one line, exit 2, nothing written, for a task without it, an unknown body, a mass on human.urdf."""
    from typer.testing import CliRunner

    from equipoise.cli import app

    runner = CliRunner()
    cases = [(["human-lift", "--body", "human-urdf"], "human-helmet only"),
             (["human-helmet", "--body", "robot"], "--body: 'robot'"),
             (["two-link-smd", "--body", "human-urdf"], "human tasks")]
    if _has_urdf():
        cases.append((["human-helmet", "--body", "human-urdf", "--mass", "60"], "de Leva body only"))
    for args, msg in cases:
        r = runner.invoke(app, ["predict", *args, "--out", str(tmp_path / "o")])
        assert r.exit_code == 2 and msg in r.output, r.output
    assert not (tmp_path / "o").exists()


def _has_urdf() -> bool:
    from equipoise.scenario.importer import shipped_human_urdf

    return shipped_human_urdf() is not None


def test_a_urdf_helmet_folder_rebuilds_the_36_dof_body_with_its_helmet():
    """A run folder's record names the body: ``animate`` and ``compare`` rebuild human.urdf, not the de Leva body."""
    from equipoise.cli.common import resolve_record

    _urdf_or_skip()
    t = resolve_record({"label": "x", "case": None, "variant": None, "human_task": "human-helmet",
                        "equipment": "helmet", "body": "human-urdf"})
    assert t.system.primary.nq == 36 and [e.name for e in t.system.equipment] == ["helmet"]
    assert "middle_cervical_Y" in t.system.primary.coordinate_names


def test_problem_file_is_the_builtin_head_turn():
    """examples/predictions/human_helmet.yaml builds the same NLP as head_turn_problem with the helmet: from
    the same interpolated start, the same minimum (1e-8)."""
    from pathlib import Path

    from equipoise.prediction.spec import load_prediction

    root = Path(__file__).resolve().parents[2]
    spec = load_prediction(root / "examples" / "predictions" / "human_helmet.yaml")
    built = head_turn_problem(helmet_system(equipment="helmet"))
    a = predict(spec.problem, transcription=HermiteSimpson(6), explore=None)
    b = predict(built, transcription=HermiteSimpson(6), explore=None)
    assert a.status == b.status == "success"
    assert abs(a.objective - b.objective) <= 1e-8 * b.objective
