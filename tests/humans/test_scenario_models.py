"""Scenario files whose model is a de Leva ``human`` or a URDF/MJCF ``file``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from equipoise.errors import InvalidModelError
from equipoise.scenario.loader import load_scenario

MODELS = Path(__file__).parent / "models"


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_human_with_a_backpack(tmp_path):
    sc = load_scenario(_write(tmp_path, """
name: stand
model:
  human: {height: 1.78, mass: 75, sex: male}
equipment:
  - {type: point-mass-spring, name: pack, site: back, mass: 15, k: [3000, 3000], c: [60, 60], dims: 2}
initial_state: {q: {ankle: 0.05}}
horizon: {t_end: 1}
"""))
    assert sc.system.primary.nv == 8 and sc.system.model.total_mass() == pytest.approx(90.0)
    np.testing.assert_allclose(sc.system.model.gravity, [0, -9.81, 0])
    assert sc.x0[sc.system.coordinate_names.index("ankle")] == 0.05


def test_model_file_relative_to_the_scenario(tmp_path):
    pytest.importorskip("mujoco")
    (tmp_path / "models").mkdir()
    shutil.copy(MODELS / "arm.urdf", tmp_path / "models" / "arm.urdf")
    sc = load_scenario(_write(tmp_path, """
model:
  file: models/arm.urdf
  sites: [{name: grip, body: hand, pos: [0, 0, -0.06]}]
equipment: [{type: spring-mass-damper, name: smd, site: grip, mass: 0.5, k: 200, c: 2}]
initial_state: {q: {elbow: 0.3}}
horizon: {t_end: 0.5}
"""))
    assert sc.system.primary.coordinate_names == ("shoulder_z", "shoulder_x", "elbow", "slide")
    np.testing.assert_allclose(sc.system.model.gravity, [0, 0, -9.81])  # the file's gravity (MuJoCo's URDF default)
    np.testing.assert_allclose(sc.system.primary.site("grip").p_BS, [0, 0, -0.06])


def test_file_errors_name_the_key(tmp_path):
    pytest.importorskip("mujoco")
    shutil.copy(MODELS / "coupled.xml", tmp_path / "coupled.xml")
    with pytest.raises(InvalidModelError, match=r"s.yaml:3: model.file: .*coupled.xml: equality constraints"):
        load_scenario(_write(tmp_path, "model:\n  name: c\n  file: coupled.xml\nequipment: []\nhorizon: {t_end: 1}\n"))
    sc = load_scenario(_write(tmp_path, "model:\n  file: coupled.xml\n  drop: [equalities]\nequipment: []\n"
                                        "horizon: {t_end: 1}\n"))
    assert sc.system.primary.nv == 2
    with pytest.raises(InvalidModelError, match="no such file"):
        load_scenario(_write(tmp_path, "model: {file: none.urdf}\nequipment: []\nhorizon: {t_end: 1}\n"))
    with pytest.raises(InvalidModelError, match="not file and planar_chain"):
        load_scenario(_write(tmp_path, "model: {file: coupled.xml, planar_chain: {lengths: [1], masses: [1]}}\n"
                                       "equipment: []\nhorizon: {t_end: 1}\n"))
    with pytest.raises(InvalidModelError, match="model.base: applies to a model file only"):
        load_scenario(_write(tmp_path, "model: {base: x, planar_chain: {lengths: [1], masses: [1]}}\n"
                                       "equipment: []\nhorizon: {t_end: 1}\n"))
    with pytest.raises(InvalidModelError, match="model.human: .*loop"):
        load_scenario(_write(tmp_path, "model: {human: {height: 1.7, mass: 60, sex: female, plane: 3d, base: feet}}\n"
                                       "equipment: []\nhorizon: {t_end: 1}\n"))
