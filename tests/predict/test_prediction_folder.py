"""A predict folder is a full run folder: trajectory files, OpenSim exports, animation, a report that leads
with what was asked and what came out; ``equipoise animate`` and ``load_run`` read it."""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.report.rundir import load_run
from equipoise.results import Trajectory

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

RUN_FILES = ("trajectory.csv", "trajectory.h5", "trajectory.sto", "states.sto", "coordinates.mot", "summary.json",
             "coordinates.png", "joint_torques.png", "animation.gif", "report.html")
PREDICTION_FIGURES = ("theta.png", "theta_dot.png", "tau.png", "equipment.png", "reaction_force.png")


def _text(report: Path) -> str:
    """The report's visible text (images and styles removed)."""
    s = re.sub(r'src="data:[^"]*"', "", report.read_text())
    s = re.sub(r"<(style|script)>.*?</\1>", "", s, flags=re.S)
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", s))


@pytest.fixture(scope="module")
def free_fall(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pred") / "ff"
    res = runner.invoke(app, ["predict", "two-link-smd", "--case", "horizontal", "--intervals", "20",
                              "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out


def test_predict_folder_holds_what_a_simulate_folder_holds(free_fall):
    for name in RUN_FILES + PREDICTION_FIGURES:
        assert (free_fall / name).is_file() and (free_fall / name).stat().st_size > 100, name
    summary = json.loads((free_fall / "summary.json").read_text())
    assert summary["units"]["tau_theta1"] == "N·m" and summary["units"]["theta1"] == "rad"
    assert summary["versions"]["casadi"] and summary["target"]["case"] == "two-link-smd"
    assert summary["status"] == "success" and "objective" in summary
    traj = load_run(free_fall)  # the HDF5 file: torques with units, the prediction's status
    csv = Trajectory.from_csv(free_fall / "trajectory.csv")
    assert np.array_equal(traj["tau_theta2"], csv["tau_theta2"]) and traj.units["tau_theta2"] == "N·m"
    assert len(traj) == 41  # Hermite–Simpson 20: nodes and midpoints
    mot = (free_fall / "coordinates.mot").read_text()
    assert "inDegrees=yes" in mot


def test_animate_works_on_a_predict_folder(free_fall, tmp_path):
    gif = tmp_path / "again.gif"
    res = runner.invoke(app, ["animate", str(free_fall), "--out", str(gif), "--fps", "5"])
    assert res.exit_code == 0, res.output
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


def test_prediction_report_leads_with_what_was_asked_and_what_came_out(free_fall):
    text = _text(free_fall / "report.html")
    headings = re.findall(r"<h2>(.*?)</h2>", (free_fall / "report.html").read_text())
    assert headings[:3] == ["What was asked", "What came out", "Figures"], headings
    for phrase in ("horizon [s]", "boundary conditions and waypoints", "waypoint 1", "joint limits",
                   "objective J = Σ weight · term", "objective per term", "torque per joint", "peak |τ|", "RMS τ",
                   "constraint violation", "solve wall time [s]", "distinct local minima the solve found"):
        assert phrase in text, phrase
    summary = json.loads((free_fall / "summary.json").read_text())
    peak = max(abs(Trajectory.from_csv(free_fall / "trajectory.csv")["tau_theta1"]))
    assert summary["torques"]["theta1"]["peak_abs"] == pytest.approx(peak, rel=1e-12)
    # figures carry sentences, not file names, as captions; the motion table is a few rows, not 60 of the file
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", (free_fall / "report.html").read_text())
    assert captions and not any(c.endswith((".png", ".gif")) for c in captions), captions
    assert "first 60 of" not in text and "11 of 41 samples" in text


def test_rms_torque_is_the_time_rms(free_fall):
    """RMS τ = sqrt(∫τ² dt / T): against the trapezoidal rule of the saved samples done here independently."""
    summary = json.loads((free_fall / "summary.json").read_text())
    traj = Trajectory.from_csv(free_fall / "trajectory.csv")
    t, tau = traj.time, traj["tau_theta2"]
    ref = np.sqrt(sum((t[i + 1] - t[i]) * (tau[i] ** 2 + tau[i + 1] ** 2) / 2 for i in range(len(t) - 1)) / t[-1])
    assert summary["torques"]["theta2"]["rms"] == pytest.approx(ref, rel=1e-12)


def test_problem_file_on_a_scenario_animates_and_lists_its_minima(tmp_path):
    """A problem file naming a scenario: the folder records the file (and its SHA-256), so animate rebuilds it;
    the report lists the local minima the solve found."""
    work = tmp_path / "ex"
    shutil.copytree(EXAMPLES / "scenarios", work / "scenarios")
    (work / "predictions").mkdir()
    text = (EXAMPLES / "predictions" / "lift.yaml").read_text()
    text = text.replace("intervals: 100", "intervals: 12").replace("starts: 4 ", "starts: 2 ")
    f = work / "predictions" / "lift.yaml"
    f.write_text(text)
    out = tmp_path / "lift"
    res = runner.invoke(app, ["predict", str(f), "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["target"]["prediction"] == str(f.resolve()) and summary["target"]["prediction_sha256"]
    # the minima the solve found (its coarse exploration and the starts on the file's grid), best first
    minima = summary["local_minima"]
    assert minima and all(m["starts"] for m in minima)
    assert [m["objective"] for m in minima] == sorted(m["objective"] for m in minima)
    report = _text(out / "report.html")
    assert "distinct local minima the solve found" in report and "equilibrium" in report
    assert "60" in report  # the torque limits of the file
    res = runner.invoke(app, ["animate", str(out), "--out", str(tmp_path / "a.gif"), "--fps", "5"])
    assert res.exit_code == 0, res.output
    f.write_text(text + "\n# edited\n")
    res = runner.invoke(app, ["animate", str(out), "--out", str(tmp_path / "b.gif")])
    assert res.exit_code == 2 and "changed since the run" in res.output
