"""The mass and sanity report: masses, shares and centres of mass, and each warning it can give."""

from __future__ import annotations

import numpy as np
import pytest

from equipoise.equipment.types import PointMassSpring, RigidPayload
from equipoise.model.description import Body, Inertial, Joint, Model
from equipoise.model.human import human
from equipoise.system.assembly import assemble
from equipoise.system.mass_report import mass_report

MODELS = __import__("pathlib").Path(__file__).parent / "models"


def test_human_with_backpack():
    body = human(height=1.78, mass=75.0, sex="male")
    system = assemble(body, [PointMassSpring("pack", "back", mass=15.0, k=[2000.0, 2000.0], c=[50.0, 50.0],
                                             dims=2)])
    r = mass_report(system)
    assert r.status == "ok" and not r.warnings
    assert r.total_mass == pytest.approx(90.0, rel=1e-14)
    assert r.body_mass == pytest.approx(75.0, rel=1e-14)
    assert r.equipment_mass == {"pack": pytest.approx(15.0)}
    assert r.equipment_share == pytest.approx(0.2, rel=1e-14)
    pack = next(b for b in r.bodies if b.group == "pack")
    np.testing.assert_allclose(pack.com_W, [-0.06 * 1.78, pack.com_W[1], 0.0])
    # whole centre of mass: the mass-weighted mean of the rows
    np.testing.assert_allclose(r.com_W, sum(b.mass * b.com_W for b in r.bodies) / 90.0, atol=1e-14)
    assert sum(b.share for b in r.bodies) == pytest.approx(1.0, rel=1e-14)
    assert "pack.slider_x" in r.massless
    text = "\n".join(r.lines())
    assert "equipment 15 kg = 20.0 % of body mass" in text


def test_centres_of_mass_follow_the_configuration():
    body = human(height=1.78, mass=75.0, sex="male")
    q = np.zeros(body.nq)
    q[body.coordinate_names.index("ankle")] = 0.2  # lean forward on the ankles
    up, lean = mass_report(body), mass_report(body, q)
    assert lean.com_W[0] > up.com_W[0] + 0.1
    foot = [b for b in lean.bodies if b.name == "foot"][0]
    np.testing.assert_allclose(foot.com_W, [b for b in up.bodies if b.name == "foot"][0].com_W)


def test_warnings():
    light = human(height=1.2, mass=15.0, sex="female")
    assert any("outside 20-200 kg" in w for w in mass_report(light).warnings)
    heavy_pack = assemble(human(height=1.7, mass=60.0, sex="male"),
                          [RigidPayload("anvil", "back", mass=40.0, com=[0, 0, 0], I_c=np.eye(3) * 0.1)])
    r = mass_report(heavy_pack)
    assert r.status == "warnings" and any("'anvil' weighs 40 kg, 67 %" in w for w in r.warnings)
    # a phantom foot: 12.87 kg of default-density shapes on a 75 kg body
    bodies = (Body("pelvis", Inertial(50.0, [0, 0, 0], np.eye(3))), Body("thigh", Inertial(12.13, [0, -0.2, 0],
                                                                                          np.eye(3) * 0.1)),
              Body("foot", Inertial(12.87, [0.05, 0, 0], np.eye(3) * 0.01)))
    joints = (Joint("root", "fixed", None, "pelvis"), Joint("hip", "revolute", "pelvis", "thigh"),
              Joint("ankle", "revolute", "thigh", "foot", p_PJ=[0, -0.8, 0]))
    r = mass_report(Model("imported", bodies, joints))
    assert any("'foot' holds 17.2 %" in w and "default density" in w for w in r.warnings)
    assert any("'pelvis' holds 67 %" in w for w in r.warnings)
    point = Model("human-points", (Body("pelvis", Inertial(70.0, [0, 0, 0], np.zeros((3, 3)))),),
                  (Joint("slide", "prismatic", None, "pelvis"),))
    assert any("no rotational inertia" in w for w in mass_report(point).warnings)
    # a two-link arm is not a human: no human checks
    from equipoise.model import planar_chain
    assert mass_report(planar_chain([1.0, 1.0], [1.0, 1.0])).status == "ok"


def test_density_notes_from_the_file():
    mujoco = pytest.importorskip("mujoco")
    from equipoise.scenario.importer import density_notes

    assert mujoco
    notes = density_notes(MODELS / "coupled.xml")  # two capsules, no mass or density given
    assert len(notes) == 2 and all("default density 1000" in n for n in notes)
    assert density_notes(MODELS / "arm_degree.xml") == []  # density 1100 and masses given
    assert density_notes(MODELS / "arm.urdf") == []


def _with_body(model, name, **inertial):
    from dataclasses import replace

    bodies = tuple(replace(b, inertial=replace(b.inertial, **inertial)) if b.name == name else b
                   for b in model.bodies)
    return replace(model, bodies=bodies)


def test_left_right_symmetry():
    body = human(height=1.8, mass=80.0, sex="male", plane="3d")
    assert mass_report(body).status == "ok"
    hand = body.bodies[body.body_index("hand_l")].inertial
    heavier = _with_body(body, "hand_l", mass=hand.mass * 1.2)
    assert any("'hand_r' and 'hand_l' differ in mass" in w for w in mass_report(heavier).warnings)
    # a sign slip: the left forearm's centre of mass put 8 cm to the right of its axis
    fore = body.bodies[body.body_index("forearm_l")].inertial
    slipped = _with_body(body, "forearm_l", com=fore.com + [0, 0, 0.08])
    w = [x for x in mass_report(slipped).warnings if "mirror images" in x]
    assert len(w) == 1 and "forearm" in w[0] and "0.080 m" in w[0]


def test_human_urdf_clavicle_slip():
    # example-robot-data's human.urdf gives both clavicles the same +z centre-of-mass offset
    from equipoise.bench.humans import human_urdf

    path = human_urdf()
    if path is None:
        pytest.skip("example-robot-data not installed (the 'humans' extra)")
    pytest.importorskip("mujoco")
    from equipoise.scenario.importer import load_model

    r = mass_report(load_model(path))
    assert r.warnings == ("bodies 'left_clavicle' and 'right_clavicle' are not mirror images: mirrored, one centre "
                          "of mass misses the other by 0.098 m (a sign slip in the file?)",)
