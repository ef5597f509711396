"""``simulate`` writes a run folder; ``animate DIR`` rebuilds the model from it; ``demo`` prints its reports."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.cli.common import UserError, resolve_record
from equipoise.results import Trajectory
from equipoise.report.rundir import load_run
from equipoise.results.runfolder import write_manifest

runner = CliRunner()

RUN_FILES = {"trajectory.csv", "trajectory.h5", "trajectory.sto", "states.sto", "coordinates.mot", "summary.json",
             "coordinates.png", "equipment_loads.png", "animation.gif", "view3d.html", "report.html", "manifest.json"}


def simulate(out, *extra):
    res = runner.invoke(app, ["simulate", "one-link-smd", "--t-end", "0.4", "--dt", "0.01", "--method", "rk4",
                              "--out", str(out), *extra])
    assert res.exit_code == 0, res.output
    return res


def test_simulate_writes_every_file_and_the_target(tmp_path):
    res = simulate(tmp_path / "run")
    assert "report:" in res.output
    assert {p.name for p in (tmp_path / "run").iterdir()} == RUN_FILES
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["target"] == {"label": "one-link-smd (horizontal)", "case": "one-link-smd",
                                 "variant": "horizontal"}
    assert sorted(summary["files"]) == sorted(RUN_FILES)
    assert summary["units"]["theta1"] == "rad" and summary["versions"]["casadi"]
    # the four data files hold the same numbers
    h5 = load_run(tmp_path / "run")
    for name in ("trajectory.csv", "trajectory.sto"):
        other = Trajectory.load(tmp_path / "run" / name)
        for c in h5.names:
            np.testing.assert_array_equal(other[c], h5[c])
    mot = Trajectory.load(tmp_path / "run" / "coordinates.mot")
    assert mot.names == ["theta1", "smd.r"]
    np.testing.assert_allclose(mot["theta1"], h5["theta1"], rtol=2.3e-16, atol=0)


def test_animate_rebuilds_the_model_from_a_saved_run(tmp_path):
    simulate(tmp_path / "run", "--no-animation")
    simulate(tmp_path / "ref")
    assert not (tmp_path / "run" / "animation.gif").exists()
    assert not (tmp_path / "run" / "view3d.html").exists()
    res = runner.invoke(app, ["animate", str(tmp_path / "run"), "--reference", str(tmp_path / "ref"),
                              "--fps", "10"])
    assert res.exit_code == 0, res.output
    assert Image.open(tmp_path / "run" / "animation.gif").n_frames == 5
    # a run folder with only the CSV and summary.json still animates (its manifest says so)
    (tmp_path / "ref" / "trajectory.h5").unlink()
    res = runner.invoke(app, ["animate", str(tmp_path / "ref"), "--out", str(tmp_path / "x.gif"), "--fps", "5"])
    assert res.exit_code == 2 and "trajectory.h5" in res.output and "missing" in res.output
    write_manifest(tmp_path / "ref")
    res = runner.invoke(app, ["animate", str(tmp_path / "ref"), "--out", str(tmp_path / "x.gif"), "--fps", "5"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "x.gif").exists()


def test_animate_explains_what_it_cannot_do(tmp_path):
    res = runner.invoke(app, ["animate", str(tmp_path)])
    assert res.exit_code == 2 and "manifest.json" in res.output
    simulate(tmp_path / "run", "--no-animation")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    summary["target"]["case"] = "two-link-smd"  # a different model than the one that ran
    (tmp_path / "run" / "summary.json").write_text(json.dumps(summary))
    res = runner.invoke(app, ["animate", str(tmp_path / "run")])
    assert res.exit_code == 2 and "summary.json is not the file its run wrote" in res.output
    (tmp_path / "run" / "trajectory.h5").unlink()  # so that the edited summary is what is read
    write_manifest(tmp_path / "run")  # as if the run had written them
    res = runner.invoke(app, ["animate", str(tmp_path / "run")])
    assert res.exit_code == 2 and "coordinates" in res.output
    res = runner.invoke(app, ["animate", str(tmp_path / "run"), "--format", "avi"])
    assert res.exit_code == 2 and "gif or mp4" in res.output


def test_a_changed_scenario_file_is_not_silently_used(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: x\n")
    digest = hashlib.sha256(scenario.read_bytes()).hexdigest()
    scenario.write_text("name: y\n")
    with pytest.raises(UserError, match="changed since the run"):
        resolve_record({"label": "x", "case": None, "scenario": str(scenario), "scenario_sha256": digest})
    with pytest.raises(UserError, match="no longer exists"):
        resolve_record({"label": "x", "case": None, "scenario": str(tmp_path / "gone.yaml")})


def test_demo_prints_its_reports(tmp_path):
    res = runner.invoke(app, ["demo", "--out", str(tmp_path / "demo")])
    assert res.exit_code == 0, res.output
    reports = [line.split("report: ", 1)[1].strip() for line in res.output.splitlines() if "report: " in line]
    assert reports == [str(tmp_path / "demo" / "report.html")] + \
        [str(tmp_path / "demo" / v / "report.html") for v in ("vertical", "intermediate", "horizontal")]
    overview = (tmp_path / "demo" / "report.html").read_text()
    for v in ("vertical", "intermediate", "horizontal"):
        assert f'href="{v}/report.html"' in overview
        assert (tmp_path / "demo" / v / "animation.gif").exists()
