"""``.osim`` export: the file's structure here; with OpenSim (a subprocess) its dynamics against equipoise's."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from _osim_support import every_equipment, opensim, spatial_arm

from equipoise.cases import get_case
from equipoise.dynamics.functions import model_functions
from equipoise.export.osim import euler_xyz, osim_coordinates, to_osim, write_osim
from equipoise.model.description import Body, Inertial, Joint, Model
from equipoise.results.opensim_states import coordinate_path
from equipoise.simulation.run import simulate
from equipoise.system.assembly import assemble


def _rot_xyz(a, b, c):
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def test_euler_xyz_inverts_body_fixed_rotations():
    rng = np.random.default_rng(3)
    for a, b, c in rng.uniform(-1.5, 1.5, (50, 3)):
        R = _rot_xyz(a, b, c)
        np.testing.assert_allclose(_rot_xyz(*euler_xyz(R)), R, atol=1e-15)
    R = _rot_xyz(0.3, np.pi / 2, 0.0)  # gimbal lock
    np.testing.assert_allclose(_rot_xyz(*euler_xyz(R)), R, atol=1e-15)


def test_start_state_becomes_the_defaults():
    case = get_case("two-link-smd", "horizontal")
    model = ET.fromstring(to_osim(case.system, x0=case.x0 + 0.25)).find("Model")
    n = case.system.nq
    for i, c in enumerate(model.iter("Coordinate")):
        assert float(c.find("default_value").text) == case.x0[i] + 0.25
        assert float(c.find("default_speed_value").text) == case.x0[n + i] + 0.25
    with pytest.raises(ValueError, match="x0 must hold 6 finite numbers"):
        to_osim(case.system, x0=[0.0, 1.0])


def test_structure_and_names_follow_states_sto():
    system = get_case("two-link-smd", "intermediate").system
    root = ET.fromstring(to_osim(system))
    model = root.find("Model")
    assert root.get("Version") == "40600" and "+" not in model.get("name")
    kinds = {j.get("name"): j.tag for j in model.find("JointSet/objects")}
    assert kinds == {"theta1": "PinJoint", "theta2": "PinJoint", "smd": "SliderJoint"}
    paths = osim_coordinates(system.model)
    assert paths == {c: coordinate_path(c) for c in system.coordinate_names}  # states.sto loads onto it
    spring = model.find("ForceSet/objects/SpringGeneralizedForce")
    smd = system.equipment[0]
    assert spring.find("coordinate").text == "r"
    assert [float(spring.find(k).text) for k in ("stiffness", "viscosity", "rest_length")] == [smd.k, smd.c, smd.r0]
    assert [b.get("name") for b in model.find("BodySet/objects")] == [b.name for b in system.model.bodies]
    assert {m.get("name") for m in model.find("MarkerSet/objects")} == {s.name for s in system.model.sites}
    assert [float(x) for x in model.find("gravity").text.split()] == list(system.model.gravity)


def test_point_mass_spring_is_one_custom_joint_and_clashing_names_are_written_in_full():
    system = assemble(spatial_arm(), every_equipment())
    model = ET.fromstring(to_osim(system)).find("Model")
    kinds = {j.get("name"): j.tag for j in model.find("JointSet/objects")}
    assert kinds["pms3"] == "CustomJoint" and kinds["payload"] == "WeldJoint" and kinds["epend.s"] == "SliderJoint"
    bodies = {b.get("name") for b in model.find("BodySet/objects")}
    assert "pms3.mass" in bodies and "pms3.slider_x" not in bodies  # the chain's massless inner bodies go
    paths = osim_coordinates(system.model)
    assert paths["pms2.x"] == "/jointset/pms2/x" and paths["pms3.x"] == "/jointset/pms3/pms3.x"
    assert len(set(paths.values())) == system.nq


def test_refuses_names_that_clash_once_sanitised():
    b = lambda n: Body(n, Inertial(1.0, [0.1, 0, 0], np.eye(3) * 1e-3))  # noqa: E731
    m = Model("m", (b("a b"), b("a+b")), (Joint("j1", "revolute", None, "a b"), Joint("j2", "revolute", "a b", "a+b")))
    with pytest.raises(ValueError, match="body names .*a_b"):
        to_osim(m)


def _columns(traj, coords, suffix=""):
    return np.column_stack([traj[c + suffix] for c in coords])


def test_opensim_forward_simulation_follows_the_reference(tmp_path):
    case = get_case("two-link-smd", "intermediate")
    system, coords = case.system, case.system.coordinate_names
    path = write_osim(system, tmp_path / "two-link-smd.osim", x0=case.x0)  # OpenSim starts from its defaults
    paths = osim_coordinates(system.model)
    got = opensim({"model": str(path), "coordinates": [paths[c] for c in coords],
                   "forward": {"t_end": 2.0, "dt": 0.01, "accuracy": 1e-12}}, tmp_path)
    traj = simulate(system, case.x0, t_end=2.0, dt=0.01, method="reference", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(got["time"], traj.time, atol=1e-12)
    q_err = np.abs(np.array(got["q"]) - _columns(traj, coords)).max()
    u_err = np.abs(np.array(got["u"]) - _columns(traj, coords, "_dot")).max()
    assert q_err < 1e-8 and u_err < 1e-7, (q_err, u_err)  # measured 7e-11 rad, 2.4e-10 rad/s


def test_opensim_inverse_dynamics_of_free_fall_leaves_no_residual(tmp_path):
    system = assemble(spatial_arm(), every_equipment())
    coords = system.coordinate_names
    x0 = system.initial_state(q0=[0.3, -0.4, 0.02, 0.5], v0=[0.5, -0.3, 0.1, 0.8])
    traj = simulate(system, x0, t_end=0.2, dt=0.02, method="reference")
    path = write_osim(system, tmp_path / "spatial.osim")
    paths = osim_coordinates(system.model)
    got = opensim({"model": str(path), "coordinates": [paths[c] for c in coords],
                   "inverse": {"q": _columns(traj, coords).tolist(), "u": _columns(traj, coords, "_dot").tolist(),
                               "udot": _columns(traj, coords, "_ddot").tolist()}}, tmp_path)
    assert np.abs(np.array(got["tau"])).max() < 1e-9


def _same_dynamics_as_opensim(m, path, Q, V, tmp_path, *, atol_M, atol_bias):
    """OpenSim's mass matrix and bias forces of the exported ``path`` against ``m``'s at the states ``(Q, V)``."""
    paths = osim_coordinates(m)
    got = opensim({"model": str(path), "coordinates": [paths[c] for c in m.coordinate_names],
                   "dynamics": {"q": Q.tolist(), "u": V.tolist()}}, tmp_path)
    fns = model_functions(m)
    for k in range(len(Q)):
        np.testing.assert_allclose(got["M"][k], np.array(fns["M"](Q[k])), rtol=0, atol=atol_M)
        bias = np.array(fns["id"](Q[k], V[k], np.zeros(m.nq))).ravel()
        np.testing.assert_allclose(got["bias"][k], bias, rtol=0, atol=atol_bias)


def test_opensim_mass_matrix_and_bias_of_every_equipment_type(tmp_path):
    system = assemble(spatial_arm(), every_equipment())
    m = system.model
    path = write_osim(system, tmp_path / "spatial.osim")
    Q, V = np.random.default_rng(7).uniform(-1, 1, (2, 4, m.nq))
    _same_dynamics_as_opensim(m, path, Q, V, tmp_path, atol_M=1e-12, atol_bias=1e-10)


def test_opensim_mass_matrix_of_a_floating_3d_human(tmp_path):
    from equipoise.model.human import human

    m = human(height=1.75, mass=75.0, sex="male", plane="3d", base="floating")
    path = write_osim(m, tmp_path / "human.osim")
    root = ET.parse(path).getroot().find("Model")
    assert root.find("JointSet/objects/CustomJoint") is not None  # the base's three sliders in one joint
    Q, V = np.random.default_rng(11).uniform(-0.6, 0.6, (2, 2, m.nq))
    _same_dynamics_as_opensim(m, path, Q, V, tmp_path, atol_M=1e-11, atol_bias=1e-9)


def test_cli_export_osim(tmp_path):
    from typer.testing import CliRunner

    from equipoise.cli import app

    out = tmp_path / "m" / "two-link-smd.osim"
    r = CliRunner().invoke(app, ["export-osim", "two-link-smd", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "smd.r → /jointset/smd/r" in r.output
    assert ET.parse(out).getroot().find("Model/JointSet/objects/SliderJoint").get("name") == "smd"
    r = CliRunner().invoke(app, ["export-osim", "two-link-smd", "--case", "horizontal", "--out", str(out)])
    assert r.exit_code == 0, r.output
    case = get_case("two-link-smd", "horizontal")
    theta1 = ET.parse(out).getroot().find("Model/JointSet/objects/PinJoint[@name='theta1']/coordinates/Coordinate")
    assert float(theta1.find("default_value").text) == case.x0[0]  # the case's start is OpenSim's default state
    r = CliRunner().invoke(app, ["export-osim", "human-male-3d", "--case", "horizontal", "--out", str(out)])
    assert r.exit_code == 2 and "--case applies to a built-in case" in r.output
    r = CliRunner().invoke(app, ["export-osim", "no-such-model", "--out", str(out)])
    assert r.exit_code == 2 and "unknown model 'no-such-model'" in r.output
