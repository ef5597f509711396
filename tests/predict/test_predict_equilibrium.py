"""Static equilibrium of the equipment (``equipment_initial: equilibrium``), checked against closed forms.

A pendulum along a horizontal link starts where gravity's torque is largest
and its derivative zero (plain Newton's Jacobian is singular there); one
pointing up starts on an unstable equilibrium.  Either way the stable
equilibrium hangs the bob straight below the hinge: φ_abs = −π/2, so
φ = −π/2 − Σθ (mod 2π) for a pendulum whose φ = 0 lies along the link.
"""

import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.equipment.types import Pendulum, SpringMassDamper
from equipoise.errors import EquilibriumError, InputError
from equipoise.model.builders import planar_chain
from equipoise.prediction import Effort, HermiteSimpson, PredictionProblem, StateTarget, predict, static_equilibrium
from equipoise.system.assembly import assemble

SCENARIO = """\
name: three-link-pendulum
model:
  planar_chain: {lengths: [0.5, 0.4, 0.3], masses: [2.0, 1.5, 1.0]}
equipment:
  - {type: pendulum, name: pend, site: tip3, mass: 0.5, length: 0.25}
initial_state: {q: {theta1: 0.0}}
horizon: {t_end: 1.0, dt: 0.001}
"""

PROBLEM = """\
name: three-link lift
system: {scenario: three_link_pendulum.yaml}
horizon: 0.6
objectives: [{kind: effort}]
constraints:
  initial: {q: {theta1: 0.0, theta2: 0.0, theta3: 0.0}, v: {theta1: 0.0, theta2: 0.0, theta3: 0.0}}
  final: {q: {theta1: 0.4, theta2: 0.2, theta3: 0.0}, v: {theta1: 0.0, theta2: 0.0, theta3: 0.0}}
  equipment_initial: equilibrium
transcription: {kind: hermite-simpson, intervals: 10}
"""


def _three_link(**pendulum):
    return assemble(planar_chain([0.5, 0.4, 0.3], [2.0, 1.5, 1.0]),
                    [Pendulum("pend", "tip3", mass=0.5, length=0.25, **pendulum)])


def _wrapped(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0), (0.4, -0.1, -0.3), (0.3, 0.5, 0.2)])
def test_pendulum_along_a_horizontal_link_hangs_straight_down(q):
    phi = static_equilibrium(_three_link(), q)["pend"]
    assert _wrapped(phi[0] - (-np.pi / 2 - sum(q))) == pytest.approx(0.0, abs=1e-10)
    assert phi[1] == 0.0


def test_the_stable_equilibrium_is_chosen_over_an_unstable_start():
    """Pointing up (φ = 0 along the link's normal) is an equilibrium, but unstable: the bob must hang."""
    phi = static_equilibrium(_three_link(direction=(0.0, 1.0, 0.0)), (0.0, 0.0, 0.0))["pend"][0]
    assert abs(_wrapped(phi)) == pytest.approx(np.pi, abs=1e-10)


def test_no_equilibrium_is_a_typed_error_naming_the_item():
    """A spring-less slider along the hanging link has no equilibrium under gravity."""
    system = assemble(planar_chain([1.0], [1.0]), [SpringMassDamper("slider", "tip1", mass=0.2, k=0.0, c=1.0)])
    with pytest.raises(EquilibriumError, match="'slider'.*state the initial state") as err:
        static_equilibrium(system, (-np.pi / 2,))
    assert isinstance(err.value, InputError) and err.value.items == ["slider"]


def test_predict_with_a_horizontal_pendulum_in_equilibrium():
    system = _three_link()
    names = system.primary.coordinate_names
    rest = {c: 0.0 for c in names}
    problem = PredictionProblem(system, 0.6, (Effort(),), initial=StateTarget(0.0, rest, rest),
                                final=StateTarget(0.6, {"theta1": 0.4, "theta2": 0.2, "theta3": 0.0}, rest),
                                equipment_initial="equilibrium")
    res = predict(problem, transcription=HermiteSimpson(10))
    assert res.status == "success"
    assert res.trajectory["pend.phi"][0] == pytest.approx(-np.pi / 2, abs=1e-9)


def test_cli_scenario_with_a_horizontal_pendulum_in_equilibrium(tmp_path):
    (tmp_path / "three_link_pendulum.yaml").write_text(SCENARIO)
    (tmp_path / "lift.yaml").write_text(PROBLEM)
    res = CliRunner().invoke(app, ["predict", str(tmp_path / "lift.yaml"), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output


def test_cli_no_equilibrium_exits_2_naming_the_file_and_key(tmp_path):
    (tmp_path / "slider.yaml").write_text(
        "name: slider\nmodel:\n  planar_chain: {lengths: [1.0], masses: [1.0]}\nequipment:\n"
        "  - {type: spring-mass-damper, name: slider, site: tip1, mass: 0.2, k: 0.0, c: 1.0}\n"
        "initial_state: {q: {theta1: 0.0}}\nhorizon: {t_end: 1.0, dt: 0.001}\n")
    f = tmp_path / "problem.yaml"
    f.write_text("system: {scenario: slider.yaml}\nhorizon: 0.6\nobjectives: [{kind: effort}]\nconstraints:\n"
                 "  initial: {q: {theta1: -1.5707963267948966}, v: {theta1: 0.0}}\n"
                 "  final: {q: {theta1: 0.0}, v: {theta1: 0.0}}\n  equipment_initial: equilibrium\n")
    res = CliRunner().invoke(app, ["predict", str(f), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "problem.yaml" in res.output and "equipment_initial" in res.output and "'slider'" in res.output
    assert "Traceback" not in res.output
