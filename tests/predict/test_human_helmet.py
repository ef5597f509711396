"""The helmet head turn on the 3D body: the task met, neck torques against Pinocchio, the helmet's statics."""

import numpy as np
import pytest

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.human_tasks import HELMET_AHEAD, HELMET_KG, TURN_RAD, head_turn_problem, helmet_system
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


def test_neck_torques_match_pinocchio(turn):
    pin = pytest.importorskip("pinocchio")
    from equipoise.export.pinocchio import to_pinocchio

    pr, r = turn
    system, tr = pr.system, r.trajectory
    ex = to_pinocchio(system.model)
    data = ex.model.createData()
    dev = system.equipment[-1]
    sl = system.equipment_slice(dev.name)
    worst, scale = 0.0, 0.0
    for k in range(0, tr.time.size, 2):
        q, v, a = (np.array([tr[c + s][k] for c in system.coordinate_names]) for s in ("", "_dot", "_ddot"))
        tau = ex.v_from_pin(pin.rnea(ex.model, data, ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(a)))
        expected = np.r_[[tr[f"tau_{c}"][k] for c in pr.coordinates], -dev.k * q[sl] - dev.c * v[sl]]
        worst, scale = max(worst, float(np.max(np.abs(tau - expected)))), max(scale, float(np.max(np.abs(tau))))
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
