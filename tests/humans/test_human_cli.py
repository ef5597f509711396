"""``equipoise humans`` and ``equipoise inspect``."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from equipoise.cli import app

runner = CliRunner()
MODELS = Path(__file__).parent / "models"


def test_humans_lists_bodies_and_sites():
    r = runner.invoke(app, ["humans"], terminal_width=200)
    assert r.exit_code == 0, r.output
    for name in ("human-male-sagittal", "human-female-3d", "pelvis_belt", "hand_r", "head_top"):
        assert name in r.output


def test_inspect_builtin_human():
    r = runner.invoke(app, ["inspect", "human-male-sagittal"], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "8 coordinates" in r.output and "total 73 kg" in r.output and "mass report: ok" in r.output
    assert "pelvis_belt" in r.output


def test_inspect_case_shows_equipment_share():
    r = runner.invoke(app, ["inspect", "two-link-smd"], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "[smd]" in r.output and "of body mass" in r.output


def test_inspect_files():
    pytest.importorskip("mujoco")
    r = runner.invoke(app, ["inspect", str(MODELS / "arm.urdf")], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "shoulder_virtual" in r.output and "total 7.55 kg" in r.output
    r = runner.invoke(app, ["inspect", str(MODELS / "coupled.xml")], terminal_width=200)
    assert r.exit_code == 2 and "joint j1 - j2" in r.output and "--drop equalities" in r.output
    r = runner.invoke(app, ["inspect", str(MODELS / "coupled.xml"), "--drop", "equalities"], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "default density 1000" in r.output and "mass report: warnings" in r.output


def test_inspect_errors():
    r = runner.invoke(app, ["inspect", "nobody"])
    assert r.exit_code == 2 and "unknown model 'nobody'" in r.output
    r = runner.invoke(app, ["inspect", "human-male-3d", "--base", "floating"])
    assert r.exit_code == 2 and "apply to model files (URDF, MJCF, .osim) only" in r.output
