"""``equipoise ik``: the committed example markers give the simulated swing back, to the noise; errors exit 2."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.results import Trajectory
from equipoise.results.markers import read_c3d, read_trc
from equipoise.results.runfolder import verify_run_folder

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "markers"
runner = CliRunner()


@pytest.mark.parametrize("name", ["swing.trc", "swing.c3d"])
def test_ik_on_the_example_recovers_the_simulated_swing(tmp_path, name, request):
    if name.endswith(".c3d"):
        request.getfixturevalue("ezc3d")
    out = tmp_path / "ik"
    r = runner.invoke(app, ["ik", str(EXAMPLE / name), "--model", "two-link-smd", "--out", str(out)])
    assert r.exit_code == 0, r.output
    verify_run_folder(out)
    files = {p.name for p in out.iterdir()}
    assert {"ik.csv", "ik.mot", "residuals.csv", "summary.json", "report.html", "manifest.json"} <= files
    ik, truth = Trajectory.from_csv(out / "ik.csv"), Trajectory.from_csv(EXAMPLE / "swing_truth.csv")
    assert ik.names == ["theta1", "theta2"]
    np.testing.assert_allclose(ik.time, truth.time, rtol=0, atol=1e-12)  # C3D: frame / rate
    # 1 mm of noise on markers 1.2 m and 0.9 m out: measured RMS 0.9e-3 and 2.3e-3 rad
    for c in ("theta1", "theta2"):
        assert np.sqrt(np.mean((ik[c] - truth[c]) ** 2)) < 4e-3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success" and summary["frames_converged"] == 101
    assert 1e-3 < summary["residual_rms_m"]["tip1"] < 2e-3  # sqrt(3) σ less what the fit absorbs
    res = (out / "residuals.csv").read_text().splitlines()
    assert res[0] == "time,tip1,tip2" and res[41].startswith("0.4,,")  # tip1 not seen from 0.40 s


def test_example_files_are_what_the_script_makes(tmp_path, monkeypatch, ezc3d):
    monkeypatch.setattr(sys, "argv", ["make_markers.py", str(tmp_path)])
    runpy.run_path(str(EXAMPLE / "make_markers.py"), run_name="__main__")
    made, kept = read_trc(tmp_path / "swing.trc"), read_trc(EXAMPLE / "swing.trc")
    np.testing.assert_allclose(made.positions, kept.positions, rtol=1e-12, atol=1e-15)
    assert np.array_equal(np.isnan(made.positions), np.isnan(kept.positions))
    np.testing.assert_allclose(read_c3d(tmp_path / "swing.c3d").positions, read_c3d(EXAMPLE / "swing.c3d").positions,
                               rtol=1e-6)


def test_ik_user_errors_exit_2(tmp_path):
    bad = tmp_path / "bad.trc"
    bad.write_text("hello\n")
    cases = [(["ik", str(bad), "--model", "two-link-smd"], "bad.trc:1: not a .trc file"),
             (["ik", str(EXAMPLE / "swing.trc"), "--model", "no-such-model"], "unknown model 'no-such-model'"),
             (["ik", str(EXAMPLE / "swing.trc"), "--model", "human-male-sagittal"], "none of the markers"),
             (["ik", str(EXAMPLE / "swing.trc"), "--model", "two-link-smd", "--site", "tip1"], "--site takes MARKER=VALUE"),
             (["ik", str(EXAMPLE / "swing.trc"), "--model", "two-link-smd", "--weight", "tip1=x"], "not a number"),
             (["ik", str(tmp_path / "none.trc"), "--model", "two-link-smd"], "none.trc")]
    for args, message in cases:
        r = runner.invoke(app, [*args, "--out", str(tmp_path / "out")])
        assert r.exit_code == 2, (args, r.output)
        assert message in r.output.replace("\n", ""), (args, r.output)
        assert r.exception is None or isinstance(r.exception, SystemExit)
    assert not (tmp_path / "out").exists()


def test_predict_tracks_markers_through_ik(tmp_path):
    out = tmp_path / "follow"
    r = runner.invoke(app, ["predict", "two-link-smd", "--case", "intermediate", "--objective", "track",
                            "--track", str(EXAMPLE / "swing.trc"), "--intervals", "90", "--out", str(out)])
    assert r.exit_code == 0, r.output
    pred, truth = Trajectory.from_csv(out / "trajectory.csv"), Trajectory.from_csv(EXAMPLE / "swing_truth.csv")
    assert json.loads((out / "summary.json").read_text())["status"] == "success"
    for c in ("theta1", "theta2"):  # 1 mm marker noise: the IK angles are within ~2e-3 rad RMS
        assert np.sqrt(np.mean((pred[c] - np.interp(pred.time, truth.time, truth[c])) ** 2)) < 3e-3
