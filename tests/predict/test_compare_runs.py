"""``equipoise compare``: statistics by closed form, the cost table, the folder; ``predict human-lift`` refusals."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.report.compare_runs import Comparison, joint_stats, write_comparison
from equipoise.results.trajectory import Trajectory

runner = CliRunner()


def _run(scale: float) -> Trajectory:
    t = np.linspace(0.0, 2.0, 2001)
    return Trajectory(t, {"tau_hip": scale * 3.0 * np.ones_like(t), "tau_lumbar": scale * np.sin(np.pi * t),
                          "pack.Fy": -scale * 100.0 * np.ones_like(t)}, {})


def test_joint_stats_by_closed_form():
    s = joint_stats(_run(1.0))
    assert np.isclose(s["hip"]["effort"], 18.0) and np.isclose(s["hip"]["rms"], 3.0) and s["hip"]["peak"] == 3.0
    # ∫_0^2 sin²(πt) dt = 1 (trapezoidal rule on 2001 samples: exact to 1e-6)
    assert abs(s["lumbar"]["effort"] - 1.0) < 1e-6 and abs(s["lumbar"]["rms"] - np.sqrt(0.5)) < 1e-6


def test_costs_are_b_minus_a_and_the_folder_is_complete(tmp_path):
    a, b = _run(1.0), _run(2.0)
    c = Comparison("bare", "pack", a, b, joint_stats(a), joint_stats(b))
    rows = {r["joint"]: r for r in c.costs()}
    assert np.isclose(rows["hip"]["effort_change"], 3 * 18.0) and np.isclose(rows["hip"]["effort_change_pct"], 300)
    assert np.isclose(rows["total"]["effort_a"], 19.0, atol=1e-6) and rows["total"]["peak_b"] == 6.0
    out = write_comparison(c, tmp_path / "cmp")
    for f in ("comparison.json", "costs.csv", "report.html", "manifest.json", "report/costs.png",
              "report/torques.png", "report/low_back.png", "report/equipment.png"):
        assert (out / f).is_file(), f
    doc = json.loads((out / "comparison.json").read_text())
    assert doc["b"]["low_back_peak_Nm"] == 2.0


def test_compare_refuses_a_missing_folder(tmp_path):
    r = runner.invoke(app, ["compare", str(tmp_path / "nope"), str(tmp_path / "nope2"), "--out", str(tmp_path / "c")])
    assert r.exit_code == 2 and "no such run folder" in r.output


def test_predict_human_lift_refuses_unknown_equipment_and_stray_options(tmp_path):
    r = runner.invoke(app, ["predict", "human-lift", "--equipment", "jetpack", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--equipment" in r.output
    r = runner.invoke(app, ["predict", "two-link-smd", "--mass", "80", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "human tasks" in r.output
    for extra in (["--case", "vertical"], ["--coupling", "staggered"], ["--starts", "3"], ["--no-explore"]):
        r = runner.invoke(app, ["predict", "human-lift", *extra, "--out", str(tmp_path / "o")])
        assert r.exit_code == 2 and f"not {extra[0]}" in r.output, r.output
    assert not (tmp_path / "o").exists()


def test_predict_human_helmet_refuses_the_lift_s_equipment(tmp_path):
    r = runner.invoke(app, ["predict", "human-helmet", "--equipment", "backpack", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "helmet-device" in r.output


def test_compare_two_predict_folders_end_to_end(tmp_path):
    """Two small predictions of the thesis arm's lift (two grids); compare writes its folder and prints the total.
    (The human tasks' own folders take long to plot, so they are compared through the API above.)"""
    for name, n in (("a", "10"), ("b", "12")):
        r = runner.invoke(app, ["predict", "two-link-smd", "--task", "lift", "--intervals", n, "--no-explore",
                                "--out", str(tmp_path / name)])
        assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "c")])
    assert r.exit_code == 0, r.output
    assert "total effort" in r.output and (tmp_path / "c" / "report" / "costs.png").is_file()
    costs = json.loads((tmp_path / "c" / "comparison.json").read_text())["costs"]
    assert [row["joint"] for row in costs] == ["theta1", "theta2", "total"]
    page = (tmp_path / "c" / "report.html").read_text(encoding="utf-8")  # both models rebuilt: one 3D view
    assert page.count('id="view3d"') == 1 and '"name":"a: body"' in page and '"name":"b: body"' in page
    r = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--no-view3d",
                            "--out", str(tmp_path / "plain")])
    assert r.exit_code == 0 and 'id="view3d"' not in (tmp_path / "plain" / "report.html").read_text()
    before = sorted(p.name for p in (tmp_path / "a").iterdir())
    for out in (tmp_path / "a", tmp_path / "a" / "sub"):  # the comparison would replace a run it reads
        r = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out)])
        assert r.exit_code == 2 and "inside the run folder" in r.output
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == before


def test_a_human_task_folder_names_what_rebuilds_its_body():
    """animate rebuilds a human task's system from its run record: the task, its equipment, mass and height."""
    from equipoise.cli.common import resolve_record

    t = resolve_record({"label": "x", "case": None, "variant": None, "human_task": "human-lift",
                        "equipment": "backpack", "mass": 80.0})
    assert [e.name for e in t.system.equipment] == ["box", "backpack"]
    assert t.system.primary.total_mass() == pytest.approx(80.0)
    t = resolve_record({"label": "x", "case": None, "variant": None, "human_task": "human-helmet",
                        "equipment": "helmet"})
    assert [e.name for e in t.system.equipment] == ["helmet"]


def test_compare_refuses_the_3d_view_of_a_run_that_does_not_say_its_model(tmp_path):
    from equipoise.report.rundir import write_run

    t = np.linspace(0.0, 1.0, 11)
    for name in ("a", "b"):  # no target in summary.json
        write_run(Trajectory(t, {"hip": t, "tau_hip": 2 * t}, meta={"coordinates": ["hip"]}), tmp_path / name,
                  animation=False)
    r = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "c")])
    assert r.exit_code == 2 and "cannot rebuild the model" in r.output and "--no-view3d" in r.output, r.output
    assert not (tmp_path / "c").exists()
    r = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--no-view3d",
                            "--out", str(tmp_path / "c")])
    assert r.exit_code == 0 and (tmp_path / "c" / "report.html").is_file(), r.output
