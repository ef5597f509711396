"""The built-in case human-stand: a standing human holding its posture, a backpack swaying on springs."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cases import CASES, get_case
from equipoise.cases.human_stand import BACKPACK, HEIGHT_M, human_stand
from equipoise.cli.app import app
from equipoise.simulation.run import simulate
from equipoise.system.signals import PDController

BODY = ("ankle", "knee", "hip", "lumbar", "neck", "shoulder", "elbow", "wrist")
G = 9.81


def _run(system, x0, ctrl, t_end, dt=2e-3):
    return simulate(system, x0, t_end=t_end, dt=dt, tau=ctrl)


def test_case_builds_with_its_controller():
    assert "human-stand" in CASES
    c = get_case("human-stand")
    assert c.default_variant == "backpack" and isinstance(c.tau, PDController)
    assert c.system.coordinate_names == (*BODY, "backpack.x", "backpack.y")
    assert [e.name for e in c.system.equipment] == ["backpack"]
    with pytest.raises(KeyError, match="no-backpack"):
        get_case("human-stand", "vertical")


def test_feedforward_is_the_backpack_weight_about_each_joint_below_the_back():
    # every body centre of mass is on the vertical line through the joints at q = 0, so the static
    # torques are the backpack's weight times its lever arm: back (0.06 height) plus the pack's 0.10 m
    system, x0, ctrl = human_stand(push_mps=0.0)
    lever = 0.06 * HEIGHT_M + abs(BACKPACK["rest"][0])
    ff = np.abs(np.asarray(ctrl.feedforward))
    np.testing.assert_allclose(ff[:4], BACKPACK["mass"] * G * lever, rtol=1e-12)
    np.testing.assert_allclose(ff[4:], 0.0, atol=1e-12)
    # the pack hangs at its static sag m g / k
    np.testing.assert_allclose(x0[9], -BACKPACK["mass"] * G / BACKPACK["k"], rtol=1e-12)
    assert np.all(np.asarray(ctrl.kp) > 0) and np.all(np.asarray(ctrl.kd) > 0)
    # the ankle's stiffness dwarfs gravity's toppling stiffness m g h (whole body, centre of mass ~1 m up)
    assert ctrl.kp[0] > 10 * 90.0 * G * 1.0


def test_unpushed_stance_is_an_exact_equilibrium():
    system, x0, ctrl = human_stand(push_mps=0.0)
    traj = _run(system, x0, ctrl, 0.2)
    names = system.coordinate_names
    acc = np.array([traj[f"{c}_ddot"] for c in names])
    assert np.abs(acc[:, 0]).max() < 1e-10
    assert max(np.abs(traj[c] - x0[i]).max() for i, c in enumerate(names)) < 1e-10


def test_push_sways_the_backpack_and_the_posture_holds():
    c = get_case("human-stand", "backpack")
    traj = _run(c.system, c.x0, c.tau, 3.0)
    worst = max(np.abs(traj[j]).max() for j in BODY)
    assert worst < math.radians(5.0)
    x = traj["backpack.x"]
    t = traj.time
    early, late = np.abs(x[t < 0.5]).max(), np.abs(x[t > 2.0]).max()
    assert early > 0.01  # a visible sway (cm)
    assert late < 0.1 * early  # that decays
    # back to the upright pose
    assert max(abs(traj[j][-1]) for j in BODY) < math.radians(0.1)


def test_no_backpack_variant_stays_at_rest():
    c = get_case("human-stand", "no-backpack")
    assert c.system.equipment == () and c.system.coordinate_names == BODY
    traj = _run(c.system, c.x0, c.tau, 0.5)
    assert max(np.abs(traj[j]).max() for j in BODY) < 1e-10


@pytest.mark.parametrize("variant", ["backpack", "no-backpack"])
def test_cli_runs_both_variants(tmp_path, variant):
    out = tmp_path / variant
    r = CliRunner().invoke(app, ["simulate", "human-stand", "--case", variant, "--t-end", "0.2", "--out", str(out),
                                 "--no-animation"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["target"] == {"label": f"human-stand ({variant})", "case": "human-stand", "variant": variant}
    html = (out / "report.html").read_text()
    assert ("point-mass-spring" in html) == (variant == "backpack")  # the loads on back
    assert "pd" in json.dumps(summary)
    assert "max joint deviation" in r.output and "max_joint_deviation_deg" in html
    assert ("max_load_on_back_N" in html) == (variant == "backpack")


def test_stance_numbers_measure_the_sway():
    from equipoise.cases.human_stand import stance_numbers

    c = get_case("human-stand")
    traj = _run(c.system, c.x0, c.tau, 1.0)
    st = stance_numbers(traj, c.system)
    x, y = traj["backpack.x"], traj["backpack.y"] - traj["backpack.y"][0]
    assert st["backpack_sway_first_m"] == pytest.approx(np.hypot(x, y)[traj.time <= 0.5].max())
    assert st["max_joint_deviation_deg"] == pytest.approx(max(np.degrees(np.abs(traj[j])).max() for j in BODY))
