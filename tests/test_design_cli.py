"""``equipoise design``: the example's run folder, and bad design files as one message with status 2."""

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from equipoise.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "design" / "lift_design.yaml"
runner = CliRunner()


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_the_example_writes_a_complete_design_folder(tmp_path):
    out = tmp_path / "design"
    r = runner.invoke(app, ["design", str(EXAMPLE), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in ("design.csv", "sensitivities.csv", "pareto.csv", "tornado.png", "front.png", "report.html",
                 "summary.json", "trajectory.csv", "manifest.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success"
    stages = [s["stage"] for s in summary["solves"]]
    assert stages[0] == "prediction" and "co-design" in stages and sum("front" in s for s in stages) == 6
    assert all(s["status"] == "success" for s in summary["solves"])
    sens = {r["parameter"]: r for r in _rows(out / "sensitivities.csv")}
    assert set(sens) == {"smd.mass", "smd.k", "smd.c", "smd.site_x", "duration"}
    assert float(sens["duration"]["dJ_dp"]) < 0 and sens["duration"]["unit"] == "s"  # more time, less effort
    assert float(sens["smd.mass"]["dJ_dp"]) > 0 and float(sens["smd.mass"]["max_abs_dtheta1_dp"]) > 0
    design = _rows(out / "design.csv")
    assert [d["design"] for d in design] == ["nominal", "co-design"]
    assert float(design[1]["objective"]) < float(design[0]["objective"])
    front = _rows(out / "pareto.csv")
    J = [float(p["objective"]) for p in front]
    assert len(front) == 6 and J == sorted(J)


def _write(tmp_path, design_block: str) -> Path:
    text = EXAMPLE.read_text().split("design:\n")[0].replace("../scenarios/", str(ROOT / "examples" / "scenarios") + "/")
    p = tmp_path / "bad.yaml"
    p.write_text(text + design_block)
    return p


@pytest.mark.parametrize("block, key", [
    ("design:\n  parameters: [smd.mass, smd.spring]\n", "design.parameters[1]"),
    ("design:\n  codesign: {smd.k: [5000, 100]}\n", "design.codesign.smd.k"),
    ("design:\n  parameters: [smd.mass]\n  extra: 1\n", "design.extra"),
    ("design:\n  front: {second: 'peak:smd.q_ddot'}\n", "design.front.second: 'peak:smd.q_ddot' names no coordinate"),
    ("design:\n  front: {second: smd.mass}\n", "design.front.values"),
    ("design: {}\n", "design: asks for nothing"),
    ("coupling: {kind: staggered}\ndesign:\n  parameters: [smd.k]\n", "coupling: a design study needs simultaneous"),
])
def test_a_bad_design_section_is_one_message_naming_the_file_and_key(tmp_path, block, key):
    path = _write(tmp_path, block)
    out = tmp_path / "out"
    r = runner.invoke(app, ["design", str(path), "--out", str(out)])
    assert r.exit_code == 2, r.output
    text = " ".join(r.output.split())
    assert "bad.yaml" in text, text
    assert key in text
    assert not out.exists()


def test_a_prediction_file_without_a_design_section_is_refused(tmp_path):
    p = tmp_path / "plain.yaml"
    p.write_text(_write(tmp_path, "").read_text())
    r = runner.invoke(app, ["design", str(p), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2 and "design: missing" in " ".join(r.output.split())


@pytest.mark.slow
def test_the_human_example_mounts_the_pack_close_and_at_a_stationary_height(tmp_path):
    out = tmp_path / "human"
    r = runner.invoke(app, ["design", str(ROOT / "examples" / "design" / "human_lean_design.yaml"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success"
    cd = summary["codesign"]
    assert cd["at_bound"] == {"backpack.site_x": "upper", "backpack.site_y": ""}
    assert cd["gradient"]["backpack.site_x"] < 0 and abs(cd["gradient"]["backpack.site_y"]) < 1e-6
    assert cd["objective"] < summary["nominal_objective"]


def test_a_missing_or_broken_file_is_one_problem_naming_it(tmp_path):
    from typer.testing import CliRunner

    from equipoise.cli import app

    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nhorizon: [1, 2\n")
    for path, what in ((tmp_path / "nope.yaml", "nope.yaml: no such file"), (bad, "bad.yaml:3:1: YAML syntax error")):
        r = CliRunner().invoke(app, ["design", str(path), "--out", str(tmp_path / "o")])
        assert r.exit_code == 2 and what in r.output, r.output
