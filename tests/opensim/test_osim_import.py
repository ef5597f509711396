"""``.osim`` import: a model written here and pose2sim's, against OpenSim's own mass matrix and bias forces
(OpenSim in a subprocess); refusals; export → import gives the same dynamics."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from _osim_support import every_equipment, opensim, spatial_arm

from equipoise.dynamics.functions import model_functions
from equipoise.errors import InvalidModelError, ModelImportError
from equipoise.export.osim import osim_coordinates, write_osim
from equipoise.model.osim import DROPPABLE, clip_inertia, load_osim
from equipoise.model.osim_xml import simm_spline
from equipoise.scenario.importer import load_model
from equipoise.system.assembly import assemble

DATA = Path(__file__).with_name("data")
POSE2SIM = DATA / "Model_Pose2Sim_simple.osim"


def _frame(name, parent, t, o):
    return (f'<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent>'
            f'<translation>{t}</translation><orientation>{o}</orientation></PhysicalOffsetFrame>')


def _axis(name, coord, axis, fn):
    return f'<TransformAxis name="{name}"><coordinates>{coord}</coordinates><axis>{axis}</axis>{fn}</TransformAxis>'


LIN = '<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>'


def _const(v):
    return f'<Constant name="function"><value>{v}</value></Constant>'


def _coord(name, default=0.0, extra=""):
    return f'<Coordinate name="{name}"><default_value>{default}</default_value>{extra}</Coordinate>'


def _body(name, mass, com, inertia, components=""):
    return (f'<Body name="{name}"><mass>{mass}</mass><mass_center>{com}</mass_center><inertia>{inertia}</inertia>'
            f'{components}</Body>')


SPLINE = ('<SimmSpline name="function"><x>0 0.5 1 1.5 2</x><y>0 0.01 0.015 0.012 0.02</y></SimmSpline>')


def model_xml(*, spline: bool = False, forces: str = "", constraints: str = "", joint_extra: str = "",
              version: str = "40600") -> str:
    """Five bodies: a floating-ish CustomJoint base (translations, constant and linear rotations with an
    intercept and a −1 slope), a Pin, a Universal, a Slider with a spring, a Weld; offset frames with
    turns on both sides, a frame offset from a body's own frame component, markers."""
    custom = "".join([
        _axis("rotation1", "base_rz", "0 0 1", LIN),
        _axis("rotation2", "base_ry", "0 1 0",
              '<MultiplierFunction name="function"><function><LinearFunction name="function">'
              '<coefficients>1 0.2</coefficients></LinearFunction></function><scale>-1</scale></MultiplierFunction>'),
        # a fixed turn after the moving ones (before them, OpenSim 4.6's velocities leave it out: see
        # docs/opensim.md)
        _axis("rotation3", "", "1 0 0", _const(0.3)),
        _axis("translation1", "base_tx", "1 0 0", LIN),
        _axis("translation2", "", "0 1 0", _const(0.9)),
        _axis("translation3", "base_tz" if not spline else "base_rz", "0 0.6 0.8",
              LIN if not spline else SPLINE),
    ])
    bodies = "".join([
        _body("pelvis", 10.0, "-0.05 0.02 0.01", "0.1 0.09 0.06 0.004 -0.002 0.001"),
        _body("thigh", 7.0, "0.01 -0.18 0.02", "0.12 0.02 0.11 0.003 0.001 -0.004",
              components=f'<components>{_frame("knee_site", "..", "0.0 -0.40 0.01", "0.1 -0.2 0.05")}</components>'),
        _body("shank", 3.0, "0.0 -0.2 0.0", "0.04 0.005 0.04 0 0 0"),
        _body("foot", 1.0, "0.05 -0.02 0.0", "0.002 0.004 0.004 0.0005 0 0"),
        _body("slider", 0.5, "0.02 0 0", "0.001 0.001 0.001 0 0 0"),
        _body("tool", 0.8, "0.0 0.05 0.02", "0.003 0.002 0.004 0 0.0003 0"),
    ])
    joints = "".join([
        f'<CustomJoint name="ground_pelvis"><socket_parent_frame>ground_offset</socket_parent_frame>'
        f'<socket_child_frame>pelvis_offset</socket_child_frame><coordinates>{_coord("base_rz", 0.1)}'
        f'{_coord("base_ry")}{_coord("base_tx")}{_coord("base_tz") if not spline else ""}</coordinates>'
        f'<frames>{_frame("ground_offset", "/ground", "0.1 0 -0.2", "0 0.4 0")}'
        f'{_frame("pelvis_offset", "/bodyset/pelvis", "0.02 0.01 0", "0.2 0 -0.1")}</frames>'
        f'<SpatialTransform>{custom}</SpatialTransform>{joint_extra}</CustomJoint>',
        f'<PinJoint name="hip"><socket_parent_frame>pelvis_offset</socket_parent_frame>'
        f'<socket_child_frame>thigh_offset</socket_child_frame><coordinates>'
        f'{_coord("hip_flexion", 0, "<range>-1 2</range><clamped>true</clamped>")}</coordinates>'
        f'<frames>{_frame("pelvis_offset", "/bodyset/pelvis", "-0.06 -0.07 0.08", "0.3 -0.2 0.1")}'
        f'{_frame("thigh_offset", "/bodyset/thigh", "0 0.01 0", "-0.1 0.2 0.3")}</frames></PinJoint>',
        f'<UniversalJoint name="knee"><socket_parent_frame>thigh_knee</socket_parent_frame>'
        f'<socket_child_frame>/bodyset/shank</socket_child_frame><coordinates>{_coord("knee_flex")}'
        f'{_coord("knee_add")}</coordinates><frames>'
        f'{_frame("thigh_knee", "/bodyset/thigh/knee_site", "0 -0.01 0", "0 0 0.2")}</frames></UniversalJoint>',
        f'<PinJoint name="ankle"><socket_parent_frame>/bodyset/shank</socket_parent_frame>'
        f'<socket_child_frame>/bodyset/foot</socket_child_frame><coordinates>{_coord("ankle_angle")}'
        f'</coordinates></PinJoint>',
        f'<SliderJoint name="rail"><socket_parent_frame>p</socket_parent_frame>'
        f'<socket_child_frame>c</socket_child_frame><coordinates>{_coord("rail_x")}</coordinates>'
        f'<frames>{_frame("p", "/bodyset/pelvis", "0.1 0.1 0", "0 0 0.7")}'
        f'{_frame("c", "/bodyset/slider", "0 0 0", "0.5 0 0")}</frames></SliderJoint>',
        f'<WeldJoint name="tool_weld"><socket_parent_frame>p</socket_parent_frame>'
        f'<socket_child_frame>/bodyset/tool</socket_child_frame>'
        f'<frames>{_frame("p", "/bodyset/slider", "0.05 0.02 0", "0.1 0.2 0.3")}</frames></WeldJoint>',
    ])
    spring = ('<SpringGeneralizedForce name="rail_spring"><coordinate>rail_x</coordinate><stiffness>80</stiffness>'
              '<rest_length>0.02</rest_length><viscosity>1.5</viscosity></SpringGeneralizedForce>')
    markers = ('<Marker name="KNEE"><socket_parent_frame>/bodyset/thigh/knee_site</socket_parent_frame>'
               '<location>0.01 0 0.05</location></Marker>'
               '<Marker name="TOE"><socket_parent_frame>/bodyset/foot</socket_parent_frame>'
               '<location>0.15 -0.03 0</location></Marker>'
               '<Marker name="FLOOR"><socket_parent_frame>/ground</socket_parent_frame>'
               '<location>0 0 0</location></Marker>')
    return (f'<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="{version}"><Model name="legs">'
            f'<gravity>0.3 -9.81 0.1</gravity><Ground name="ground"/>'
            f'<BodySet name="bodyset"><objects>{bodies}</objects></BodySet>'
            f'<JointSet name="jointset"><objects>{joints}</objects></JointSet>'
            f'<ConstraintSet name="constraintset"><objects>{constraints}</objects></ConstraintSet>'
            f'<ForceSet name="forceset"><objects>{spring}{forces}</objects></ForceSet>'
            f'<MarkerSet name="markerset"><objects>{markers}</objects></MarkerSet></Model></OpenSimDocument>')


def _write(tmp_path, name="legs.osim", **kw) -> Path:
    p = tmp_path / name
    p.write_text(model_xml(**kw))
    return p


def _coordinate_paths(path) -> dict[str, str]:
    root = ET.parse(path).getroot()
    return {c.get("name"): f"/jointset/{j.get('name')}/{c.get('name')}"
            for j in root.find("Model/JointSet/objects") for c in j.findall("coordinates/Coordinate")}


def _against_opensim(model, path, tmp_path, *, scale=1.0, n=4, **request):
    paths = _coordinate_paths(path)
    if path.parent != tmp_path:  # OpenSim writes opensim.log beside the model it loads: not into the repository
        path = Path(shutil.copy(path, tmp_path / path.name))
    rng = np.random.default_rng(5)
    Q, V = rng.uniform(-scale, scale, (2, n, model.nq))
    got = opensim({"model": str(path), "coordinates": [paths[c] for c in model.coordinate_names],
                   "dynamics": {"q": Q.tolist(), "u": V.tolist()}, **request}, tmp_path)
    fns = model_functions(model)
    err_M = max(np.abs(np.array(got["M"][k]) - np.array(fns["M"](Q[k]))).max() for k in range(n))
    err_b = max(np.abs(np.array(got["bias"][k]) - np.array(fns["id"](Q[k], V[k], 0 * Q[k])).ravel()).max()
                for k in range(n))
    return err_M, err_b


def test_reads_the_tree(tmp_path):
    m = load_osim(_write(tmp_path))
    assert m.name == "legs" and np.array_equal(m.gravity, [0.3, -9.81, 0.1])
    assert m.coordinate_names == ("base_tx", "base_tz", "base_rz", "base_ry", "hip_flexion", "knee_flex",
                                  "knee_add", "ankle_angle", "rail_x")
    assert np.isclose(m.total_mass(), 22.3)
    j = {j.name: j for j in m.joints}
    assert (j["hip_flexion"].lower, j["hip_flexion"].upper) == (-1.0, 2.0)
    assert j["rail_x"].spring.k == 80 and j["rail_x"].spring.c == 1.5 and j["rail_x"].spring.q0 == 0.02
    assert j["tool_weld"].kind == "fixed" and j["base_ry"].kind == "revolute"
    assert {s.name for s in m.sites} == {"KNEE", "TOE"}  # the ground's marker moves with nothing


def test_mass_matrix_and_bias_match_opensim(tmp_path):
    path = _write(tmp_path)
    err_M, err_b = _against_opensim(load_osim(path), path, tmp_path)
    assert err_M < 1e-12 and err_b < 1e-11, (err_M, err_b)  # measured ~1e-16 and ~1e-14


def test_pose2sim_model_matches_opensim(tmp_path):
    m = load_osim(POSE2SIM, drop=("splines",), clip_inertias=True)
    assert m.nq == 40 and abs(m.total_mass() - 75.1645) < 1e-9
    # OpenSim's side: the same knee splines frozen (by OpenSim's own SimmSpline), the same toes' inertia
    root = ET.parse(POSE2SIM).getroot()
    inertias = {}
    for b in root.find("Model/BodySet/objects"):
        v = [float(x) for x in b.find("inertia").text.split()]
        I = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
        C = clip_inertia(I)
        if not np.array_equal(C, I):
            inertias[b.get("name")] = [C[0, 0], C[1, 1], C[2, 2], C[0, 1], C[0, 2], C[1, 2]]
    assert sorted(inertias) == ["toes_l", "toes_r"]
    err_M, err_b = _against_opensim(m, POSE2SIM, tmp_path, scale=0.5, n=3, freeze_splines=True, inertias=inertias)
    assert err_M < 1e-12 and err_b < 1e-10, (err_M, err_b)  # measured 1.4e-14, 2.4e-13


def test_frozen_spline_matches_opensim(tmp_path):
    path = _write(tmp_path, spline=True)
    with pytest.raises(ModelImportError, match="CustomJoint ground_pelvis, translation axis .* spline.*"
                                               "drop=\\('splines',\\)"):
        load_osim(path)
    m = load_osim(path, drop=("splines",))
    assert "base_tz" not in m.coordinate_names
    err_M, err_b = _against_opensim(m, path, tmp_path, freeze_splines=True)
    assert err_M < 1e-12 and err_b < 1e-11, (err_M, err_b)


def test_simm_spline_reproduces_cubics_and_lines():
    x = np.array([0.0, 0.3, 0.7, 1.2, 2.0, 2.5])
    cubic = lambda t: 0.2 - t + 0.5 * t**2 - 0.3 * t**3  # noqa: E731
    for t in (0.1, 0.55, 1.9, 2.4):  # the end conditions make a cubic exact
        assert abs(simm_spline(x, cubic(x), t) - cubic(t)) < 1e-12
    assert simm_spline(x[:2], np.array([1.0, 2.0]), 0.6) == pytest.approx(3.0)


def test_refusals_name_the_element(tmp_path):
    muscle = '<Thelen2003Muscle name="vastus"/>'
    with pytest.raises(ModelImportError, match="1 muscles \\(Thelen2003Muscle vastus\\).*drop=\\('muscles',\\)"):
        load_osim(_write(tmp_path, forces=muscle))
    assert load_osim(_write(tmp_path, forces=muscle), drop=("muscles",)).nq == 9
    with pytest.raises(ModelImportError, match="1 forces \\(CoordinateActuator hip_motor\\)"):
        load_osim(_write(tmp_path, forces='<CoordinateActuator name="hip_motor"/>'))
    with pytest.raises(ModelImportError, match="1 constraints \\(WeldConstraint w\\).*'constraints'"):
        load_osim(_write(tmp_path, constraints='<WeldConstraint name="w"/>'))
    assert load_osim(_write(tmp_path, constraints='<WeldConstraint name="w"/>'), drop=("constraints",)).nq == 9
    with pytest.raises(ModelImportError, match="OpenSim 3 layout"):
        load_osim(_write(tmp_path, version="30000"))
    with pytest.raises(ModelImportError, match="drop: unknown wings"):
        load_osim(_write(tmp_path), drop=("wings",))
    assert set(DROPPABLE) == {"muscles", "forces", "constraints", "splines", "locks"}


def test_refuses_what_one_coordinate_joints_cannot_hold(tmp_path):
    xml = model_xml().replace('<coefficients>1 0</coefficients></LinearFunction></TransformAxis>'
                              '<TransformAxis name="rotation2">', '<coefficients>2 0</coefficients></LinearFunction>'
                              '</TransformAxis><TransformAxis name="rotation2">', 1)
    (tmp_path / "slope.osim").write_text(xml)
    with pytest.raises(ModelImportError, match="ground_pelvis, rotation axis .* slope 2.0"):
        load_osim(tmp_path / "slope.osim")
    xml = model_xml().replace('<UniversalJoint name="knee">', '<BallJoint name="knee">').replace(
        '</UniversalJoint>', '</BallJoint>')
    (tmp_path / "ball.osim").write_text(xml)
    with pytest.raises(ModelImportError, match="BallJoint knee: not supported"):
        load_osim(tmp_path / "ball.osim")
    xml = model_xml().replace(_coord("ankle_angle"), _coord("ankle_angle", 0, "<locked>true</locked>"))
    (tmp_path / "locked.osim").write_text(xml)
    with pytest.raises(ModelImportError, match="ankle_angle is locked"):
        load_osim(tmp_path / "locked.osim")
    assert load_osim(tmp_path / "locked.osim", drop=("locks",)).nq == 9
    with pytest.raises(InvalidModelError, match="toes_r; clip_inertias=True"):
        load_osim(POSE2SIM, drop=("splines",))


def test_load_model_reads_osim_with_extra_sites(tmp_path):
    path = _write(tmp_path)
    m = load_model(path, sites={"heel": ("foot", [-0.05, -0.03, 0.0])})
    assert m.site("heel").body == "foot" and m.nq == 9
    with pytest.raises(ModelImportError, match="base applies to URDF and MJCF"):
        load_model(path, base="floating")


def _same_dynamics(m1, m2, order):
    """M and bias of m2 (coordinates permuted by ``order``: m2's index of each m1 coordinate) equal m1's."""
    f1, f2 = model_functions(m1), model_functions(m2)
    rng = np.random.default_rng(2)
    for _ in range(3):
        q, v = rng.uniform(-1, 1, (2, m1.nq))
        q2, v2 = np.zeros(m1.nq), np.zeros(m1.nq)
        q2[order], v2[order] = q, v
        M2 = np.array(f2["M"](q2))[np.ix_(order, order)]
        b2 = np.array(f2["id"](q2, v2, 0 * q2)).ravel()[order]
        np.testing.assert_allclose(M2, np.array(f1["M"](q)), rtol=0, atol=1e-13)
        np.testing.assert_allclose(b2, np.array(f1["id"](q, v, 0 * q)).ravel(), rtol=0, atol=1e-12)


def test_export_then_import_gives_the_same_dynamics(tmp_path):
    system = assemble(spatial_arm(), every_equipment())
    m1 = system.model
    m2 = load_osim(write_osim(system, tmp_path / "rt.osim"))
    names = {c: p.rsplit("/", 1)[1] for c, p in osim_coordinates(m1).items()}
    order = [m2.coordinate_names.index(names[c]) for c in m1.coordinate_names]
    assert order == list(range(m1.nq))  # the file's order is the model's
    _same_dynamics(m1, m2, order)
    assert {s.name for s in m2.sites} == {s.name for s in m1.sites}
    f1, f2 = model_functions(m1), model_functions(m2)
    q = np.random.default_rng(4).uniform(-1, 1, m1.nq)
    for s in m1.sites:  # markers come back as sites at the same points (positions and velocities in the world)
        k1 = np.array(f1[f"kin_{s.name}"](q, q, 0 * q)).ravel()
        k2 = np.array(f2[f"kin_{s.name}"](q, q, 0 * q)).ravel()
        np.testing.assert_allclose(k2[np.r_[0:3, 12:15]], k1[np.r_[0:3, 12:15]], rtol=0, atol=1e-14)
    springs = {j.name: j.spring for j in m2.joints if j.spring is not None}
    assert springs["r"].k == system.equipment[0].k


def test_import_then_export_then_import_is_the_same(tmp_path):
    m1 = load_osim(POSE2SIM, drop=("splines",), clip_inertias=True)
    m2 = load_osim(write_osim(m1, tmp_path / "again.osim"))
    assert m2.coordinate_names == m1.coordinate_names and m2.nbodies <= m1.nbodies
    _same_dynamics(m1, m2, list(range(m1.nq)))


def test_bad_files_are_one_clear_error(tmp_path):
    good = model_xml()
    cases = {
        "truncated": (good[:300], "not well-formed XML"),
        "notosim": ("<robot name='r'/>", "not an OpenSim model"),
        "mass": (good.replace("<mass>7.0</mass>", "<mass>seven</mass>"), "body thigh: <mass> is not numbers"),
        "frame": (good.replace("<socket_parent_frame>thigh_knee</socket_parent_frame>",
                               "<socket_parent_frame>nowhere</socket_parent_frame>"), "UniversalJoint knee: no frame 'nowhere'"),
        "orphan": (good.replace("</objects></BodySet>", _body("spare", 1.0, "0 0 0", "1 1 1 0 0 0") + "</objects></BodySet>"),
                   "bodies without a joint: spare"),
        "axis": (good.replace("<axis>0 0 1</axis>", "<axis>0 0</axis>", 1), "<axis> needs 3 numbers, got 2"),
    }
    for name, (text_, message) in cases.items():
        p = tmp_path / f"{name}.osim"
        p.write_text(text_)
        with pytest.raises(ModelImportError, match=message.replace("(", "\\(").replace(")", "\\)")):
            load_osim(p)
    with pytest.raises(ModelImportError, match="no such file"):
        load_osim(tmp_path / "absent.osim")


def test_cli_inspect_and_ik_take_osim(tmp_path):
    from typer.testing import CliRunner

    from equipoise.cli import app

    r = CliRunner().invoke(app, ["inspect", str(POSE2SIM)])
    assert r.exit_code == 2 and "--drop splines" in r.output and "walker_knee_r" in r.output
    r = CliRunner().invoke(app, ["inspect", str(POSE2SIM), "--drop", "splines"])
    assert r.exit_code == 2 and "--clip-inertias" in r.output and "toes_r" in r.output
    r = CliRunner().invoke(app, ["inspect", str(POSE2SIM), "--drop", "splines", "--clip-inertias"])
    assert r.exit_code == 0, r.output
    assert "Pose2Sim_Simple" in r.output and "40 coordinates" in r.output
    r = CliRunner().invoke(app, ["inspect", "two-link-smd", "--clip-inertias"])
    assert r.exit_code == 2 and "apply to model files" in r.output
    # the exported arm comes back with its markers: ik on it gives the angles ik gives on the case
    from equipoise.cases import get_case
    from equipoise.prediction.ik import inverse_kinematics
    from equipoise.results.markers import read_trc

    osim = write_osim(get_case("two-link-smd").system, tmp_path / "arm.osim")
    swing = Path(__file__).resolve().parents[2] / "examples" / "markers" / "swing.trc"
    r = CliRunner().invoke(app, ["ik", str(swing), "--model", str(osim), "--out", str(tmp_path / "ik")])
    assert r.exit_code == 0, r.output
    got = inverse_kinematics(load_osim(osim), read_trc(swing))
    want = inverse_kinematics(get_case("two-link-smd").system.primary, read_trc(swing))
    assert got.undetermined == ("r",)  # the spring-mass-damper's slider moves no marker
    for c in ("theta1", "theta2"):
        np.testing.assert_allclose(got.coordinate(c), want.coordinate(c), rtol=0, atol=1e-9)


def test_a_scenario_puts_equipment_on_an_osim_body(tmp_path):
    """The four-link arm written as .osim, read back by a scenario file with the same equipment: the same run."""
    from equipoise.scenario.loader import load_scenario
    from equipoise.simulation.run import simulate

    example = Path(__file__).resolve().parents[2] / "examples" / "scenarios" / "four_link_two_items.yaml"
    original = load_scenario(example)
    write_osim(original.system.primary, tmp_path / "arm.osim")
    text_ = example.read_text()
    start, end = text_.index("model:"), text_.index("equipment:")
    (tmp_path / "s.yaml").write_text(text_[:start] + "model:\n  file: arm.osim  # gravity: the file's\n\n"
                                     + text_[end:])
    again = load_scenario(tmp_path / "s.yaml")
    assert again.system.coordinate_names == original.system.coordinate_names
    a = simulate(original.system, original.x0, t_end=0.5, dt=0.01)
    b = simulate(again.system, again.x0, t_end=0.5, dt=0.01)
    for c in original.system.coordinate_names:
        np.testing.assert_allclose(b[c], a[c], rtol=0, atol=1e-9)


def test_opensim_leaves_a_fixed_turn_before_a_moving_one_out_of_its_velocities(tmp_path):
    """Why the hand-written model turns after its moving rotations (docs/opensim.md, "An OpenSim quirk").

    With the constant rotation before the moving one, OpenSim's pose of the body is equipoise's, and
    equipoise's angular velocity is the derivative of that pose; OpenSim's own angular velocity is not."""
    xml = model_xml()
    second = xml.split('<TransformAxis name="rotation2">')[1].split("</TransformAxis>")[0]
    third = xml.split('<TransformAxis name="rotation3">')[1].split("</TransformAxis>")[0]
    xml = xml.replace(second, "SECOND").replace(third, second).replace("SECOND", third)  # the fixed turn first
    path = tmp_path / "before.osim"
    path.write_text(xml)
    m = load_osim(path, sites={"pelvis_frame": ("pelvis", [0.0, 0.0, 0.0])})  # the file's pelvis frame
    i = m.coordinate_names.index("base_ry")
    q = np.random.default_rng(8).uniform(-0.5, 0.5, m.nq)
    got = opensim({"model": str(path), "coordinates": [_coordinate_paths(path)[c] for c in m.coordinate_names],
                   "probe": {"body": "pelvis", "q": q.tolist(), "coordinate": i}}, tmp_path)
    e = np.zeros(m.nq)
    e[i] = 1.0
    k = np.array(model_functions(m)["kin_pelvis_frame"](q, e, 0 * q)).ravel()
    np.testing.assert_allclose(k[0:3], got["p"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(k[3:12].reshape(3, 3, order="F"), got["R"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(k[15:18], got["omega_fd"], rtol=0, atol=1e-8)  # equipoise: the derivative
    assert np.linalg.norm(np.array(got["omega"]) - np.array(got["omega_fd"])) > 0.1  # OpenSim 4.6: not
