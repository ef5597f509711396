"""Problem files and motion files: validation lists every problem; units and paths are honoured."""

import textwrap

import numpy as np
import pytest

from equipoise.prediction import InvalidProblemError, MotionFileError, Staggered, Tracking, read_motion
from equipoise.prediction.problem import static_equilibrium
from equipoise.prediction.spec import is_prediction_file, load_prediction
from equipoise.prediction.tasks import lift_system


def _write(path, text):
    path.write_text(textwrap.dedent(text))
    return path


def test_sto_in_degrees_converts_rotational_coordinates_only(tmp_path):
    f = _write(tmp_path / "m.sto", """\
        header line
        version=1
        nRows=3
        nColumns=3
        inDegrees=yes
        endheader
        time\t/jointset/shoulder/theta1/value\tslider
        0.0\t90.0\t0.5
        0.5\t45.0\t0.25
        1.0\t0.0\t0.0
        """)
    data = read_motion(f)
    assert data.in_degrees and data.column_for("theta1") == "/jointset/shoulder/theta1/value"
    t = np.array([0.0, 0.5, 1.0])
    np.testing.assert_allclose(data.values("theta1", t, rotational=True), [np.pi / 2, np.pi / 4, 0.0], atol=1e-15)
    np.testing.assert_allclose(data.values("slider", t, rotational=False), [0.5, 0.25, 0.0], atol=1e-15)
    # a cubic spline through linear data is the line itself
    assert abs(data.values("theta1", [0.25], rotational=True)[0] - 3 * np.pi / 8) < 1e-12


def test_motion_file_errors_say_where(tmp_path):
    with pytest.raises(MotionFileError, match="endheader"):
        read_motion(_write(tmp_path / "bad.mot", "time\ttheta1\n0\t1\n"))
    with pytest.raises(MotionFileError, match=r"bad2.sto:4"):
        read_motion(_write(tmp_path / "bad2.sto", "endheader\ntime\ttheta1\n0\t1\n1\t2\t3\n"))
    with pytest.raises(MotionFileError, match="increasing"):
        read_motion(_write(tmp_path / "bad3.csv", "time,theta1\n0,1\n0,2\n"))


PROBLEM = """\
    name: lift-file
    system: {case: two-link-smd, variant: vertical}
    horizon: 0.9
    objectives:
      - {kind: effort, weight: 1.0}
      - {kind: track, file: ref.csv, coordinates: [theta2], weight: 0.5}
    constraints:
      initial: system
      final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}
      waypoints: [{time: 0.45, q: {theta2: 1.0}}]
      torque_limits: {theta1: 60.0}
    transcription: {kind: bspline, intervals: 30, control_points: 13}
    coupling: {kind: staggered, relaxation: fixed, omega: 0.4, exchange: state}
    starts: 2
    """


def test_a_problem_file_builds_the_problem(tmp_path):
    _write(tmp_path / "ref.csv", "time,theta2\n0,0\n0.45,1\n0.9,0\n")
    spec = load_prediction(_write(tmp_path / "p.yaml", PROBLEM))
    pr = spec.problem
    assert is_prediction_file(tmp_path / "p.yaml")
    assert pr.name == "lift-file" and pr.horizon == 0.9 and spec.starts == 2
    assert pr.initial.q == {"theta1": -np.pi / 2, "theta2": 0.0} and pr.initial.v == {"theta1": 0.0, "theta2": 0.0}
    assert pr.final.time == 0.9 and pr.waypoints[0].time == 0.45
    assert pr.tau_limits()[0] == 60.0 and np.isinf(pr.tau_limits()[1])
    assert isinstance(pr.objectives[1], Tracking) and pr.objectives[1].weight == 0.5
    assert spec.coupling == Staggered(relaxation="fixed", omega=0.4, exchange="state")
    assert spec.transcription.control_points == 13
    np.testing.assert_array_equal(pr.equipment_x0()["smd"], [0.0, 0.0])  # the case's own start


def test_every_problem_is_listed_at_once(tmp_path):
    f = _write(tmp_path / "bad.yaml", """\
        system: {case: two-link-smd}
        horizon: 0.9
        objectives: [{kind: effort, wieght: 1.0}]
        constraints: {initial: {q: {theta1: 0.0}}, colour: blue}
        transcription: {kind: spline}
        """)
    with pytest.raises(InvalidProblemError) as info:
        load_prediction(f)
    text = "\n".join(info.value.problems)
    assert len(info.value.problems) >= 3
    for needle in ("wieght", "colour", "transcription.kind"):
        assert needle in text, text
    # semantic stage: names, limits, times and conflicts, all together
    f2 = _write(tmp_path / "bad2.yaml", """\
        system: {case: two-link-smd}
        horizon: 0.9
        objectives: [{kind: effort, weight: -1.0}, {kind: effort, normalized: true}]
        constraints:
          initial: {q: {theta1: 0.0, elbow: 1.0}}
          waypoints: [{time: 2.0, q: {theta2: 0.1}}, {time: 0.5, q: {theta2: 9.0}}]
          joint_limits: {theta1: [1.0, -1.0]}
          torque_limits: {theta2: -5.0}
        """)
    with pytest.raises(InvalidProblemError) as info:
        load_prediction(f2)
    text = "\n".join(info.value.problems)
    for needle in ("weight", "normalized", "elbow", "outside the horizon", "outside the joint limits",
                   "joint_limits.theta1", "torque_limits.theta2"):
        assert needle in text, text


def test_static_equilibrium_of_the_hanging_spring_mass_damper():
    """Hanging arm: the mass stretches the spring by m g / k along the link (closed form)."""
    for m, k in ((0.2, 1e3), (2.0, 1e2)):
        x = static_equilibrium(lift_system(mass=m, k=k), [-np.pi / 2, 0.0])["smd"]
        np.testing.assert_allclose(x, [m * 9.81 / k, 0.0], atol=1e-13)


def test_the_example_problem_file_loads():
    from pathlib import Path

    spec = load_prediction(Path(__file__).resolve().parents[2] / "examples" / "predictions" / "lift.yaml")
    assert spec.problem.name == "lift" and spec.starts == 4
    assert spec.problem.system.model.nq == 3 and list(spec.problem.tau_limits()) == [60.0, 40.0]


def test_csv_rows_of_the_wrong_width_are_errors(tmp_path):
    """Three 2-value rows under a 3-column header hold 6 numbers, which a reshape would silently regroup
    into two scrambled rows; each row must have one value per column, and the error names the line."""
    with pytest.raises(MotionFileError, match=r"short.csv:2: 2 values for 3 columns"):
        read_motion(_write(tmp_path / "short.csv", "time,theta1,theta2\n0,1\n0.5,2\n1,3\n"))
    with pytest.raises(MotionFileError, match=r"ragged.csv:3"):
        read_motion(_write(tmp_path / "ragged.csv", "time,theta1\n0,1\n0.5,2,7\n"))


def test_problem_file_states_the_equipment_start_as_the_thesis_or_as_equilibrium(tmp_path):
    """``equipment_initial``: the thesis's r(0) = ṙ(0) = 0, or static equilibrium r(0) = m g / k (hanging arm)."""
    from equipoise.prediction.spec import load_prediction

    text = ("system: {case: two-link-smd}\nhorizon: 0.9\nobjectives: [{kind: effort}]\n"
            "constraints:\n  initial: {q: {theta1: -1.5707963267948966, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}\n"
            "  final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}\n  equipment_initial: EQ\n")
    starts = {}
    for key, value in (("thesis", "{smd: {q: [0.0], v: [0.0]}}"), ("equilibrium", "equilibrium")):
        f = tmp_path / f"{key}.yaml"
        f.write_text(text.replace("EQ", value))
        starts[key] = load_prediction(f).problem.equipment_x0()["smd"]
    assert np.array_equal(starts["thesis"], [0.0, 0.0])
    assert starts["equilibrium"] == pytest.approx([0.2 * 9.81 / 1000.0, 0.0], rel=1e-12)
