"""Follow-mocap straight from markers (``MarkerTracking``): markers made from the free fall are tracked back to it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.dynamics.kinematics import site_kinematics
from equipoise.errors import InvalidProblemError
from equipoise.prediction import Effort, HermiteSimpson, predict
from equipoise.prediction.markertrack import MarkerTracking
from equipoise.prediction.tasks import TRACK_EFFORT_WEIGHT, free_fall_problem, reference_free_fall
from equipoise.results.markers import MarkerData


def _markers(system, traj, rate=100.0, *, drop=slice(0, 0)):
    arm = system.primary
    keep = np.isclose((traj.time * rate) % 1.0, 0.0, atol=1e-6) | np.isclose((traj.time * rate) % 1.0, 1.0, atol=1e-6)
    t = traj.time[keep]
    q = np.column_stack([traj[c][keep] for c in arm.coordinate_names])
    names = ("tip1", "tip2")
    pos = np.array([[np.array(site_kinematics(arm, s, qk).p_WS).reshape(3) for s in names] for qk in q])
    pos[drop, 0] = np.nan
    return MarkerData(t, names, pos, rate)


@pytest.fixture(scope="module")
def free_fall():
    case = get_case("two-link-smd", "intermediate")
    ref = reference_free_fall(case.system, case.x0)
    return case, ref


def test_tracking_markers_reproduces_the_motion(free_fall):
    case, ref = free_fall
    markers = _markers(case.system, ref, drop=slice(40, 50))  # tip1 unseen 0.40-0.49 s
    base = free_fall_problem(case.system, case.x0, ref, variant="intermediate", objective="track")
    problem = replace(base, objectives=(MarkerTracking(case.system.primary, markers),
                                        Effort(weight=TRACK_EFFORT_WEIGHT)))
    r = predict(problem, transcription=HermiteSimpson(90))
    assert r.status == "success", r.return_status
    traj = r.trajectory
    # noise-free markers: the free fall back, the equipment's too (measured 9e-8, 2.4e-7 rad and 1.4e-6 m)
    for c in (*case.system.primary.coordinate_names, "smd.r"):
        err = np.abs(traj[c] - np.interp(traj.time, ref.time, ref[c])).max()
        assert err < 1e-5, (c, err)
    assert r.objective_terms["track_markers"] < 1e-9


def test_parameters_mask_dropped_frames_and_interpolate(free_fall):
    case, ref = free_fall
    markers = _markers(case.system, ref, drop=slice(40, 50))
    term = MarkerTracking(case.system.primary, markers, weights={"tip2": 2.0})
    t = np.array([0.0, 0.005, 0.395, 0.40, 0.45, 0.495, 0.50, 0.505])
    P = term.parameters(("theta1", "theta2"), (True, True), t)
    assert P.shape == (8, t.size)
    np.testing.assert_array_equal(P[3], [1, 1, 0, 0, 0, 0, 1, 1])  # tip1: unseen 0.40..0.49, so 0.395 (to 0.40) too
    np.testing.assert_array_equal(P[7], 2.0)
    np.testing.assert_allclose(P[4:7, 0], markers.positions[0, 1], rtol=0, atol=1e-15)


def test_problems_are_named(free_fall):
    case, ref = free_fall
    markers = _markers(case.system, ref)
    base = free_fall_problem(case.system, case.x0, ref, variant="intermediate", objective="track")
    short = MarkerData(markers.time[:30], markers.names, markers.positions[:30], markers.rate)
    with pytest.raises(InvalidProblemError) as exc:
        replace(base, objectives=(MarkerTracking(case.system.primary, short, weights={"nose": 1.0}),))
    msg = str(exc.value)
    assert "the markers cover [0.0, 0.29" in msg and "'nose' is not a marker on the model" in msg


def test_cli_predict_tracks_the_example_markers_directly(tmp_path):
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from equipoise.cli import app
    from equipoise.results import Trajectory

    example = Path(__file__).resolve().parents[2] / "examples" / "markers"
    out = tmp_path / "follow"
    r = CliRunner().invoke(app, ["predict", "two-link-smd", "--case", "intermediate", "--objective", "track",
                                 "--track", str(example / "swing.trc"), "--track-mode", "markers", "--intervals", "90",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert json.loads((out / "summary.json").read_text())["status"] == "success"
    pred, truth = Trajectory.from_csv(out / "trajectory.csv"), Trajectory.from_csv(example / "swing_truth.csv")
    for c in ("theta1", "theta2"):  # 1 mm of marker noise
        assert np.sqrt(np.mean((pred[c] - np.interp(pred.time, truth.time, truth[c])) ** 2)) < 3e-3
    r = CliRunner().invoke(app, ["predict", "two-link-smd", "--objective", "track", "--track-mode", "markers",
                                 "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--track-mode applies to --track MARKERS" in r.output
    r = CliRunner().invoke(app, ["predict", "two-link-smd", "--objective", "track", "--track",
                                 str(example / "swing_truth.csv"), "--track-mode", "markers", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "needs a marker file" in r.output
