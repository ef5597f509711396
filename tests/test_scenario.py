"""Scenario files: the examples load, the thesis case is reproduced exactly, every invalid input is
refused with its own message, random valid scenarios round-trip and build, and the CLI runs them."""

from __future__ import annotations

import copy
import glob
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import equipoise.scenario.loader as scenario_mod
from equipoise import simulate
from equipoise.cases import get_case
from equipoise.model import InvalidModelError
from equipoise.scenario.loader import load_scenario, scenario_from_dict
from equipoise.scenario.schema import rotation_rpy

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(glob.glob(str(ROOT / "examples" / "scenarios" / "*.yaml")))
HYPO = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


# --- helpers ---------------------------------------------------------------------------------------
def chain_doc() -> dict:
    return {"name": "chain", "horizon": {"t_end": 1.0, "dt": 0.01},
            "model": {"planar_chain": {"lengths": [1.0, 0.8], "masses": [1.0, 0.5]}},
            "equipment": [{"type": "spring-mass-damper", "name": "smd", "site": "tip2",
                           "mass": 0.2, "k": 100.0, "c": 2.0}],
            "initial_state": {"q": {"theta1": 0.1}}}


def tree_doc() -> dict:
    """Two bodies (a revolute and a prismatic joint), two sites and one item of each type."""
    return {"name": "tree", "horizon": {"t_end": 1.0},
            "model": {"gravity": [0.0, 0.0, -9.81],
                      "bodies": [{"name": "a", "mass": 1.0, "com": [0.5, 0, 0], "inertia": [0.01, 0.1, 0.1]},
                                 {"name": "b", "mass": 0.5, "inertia": [0.01, 0.01, 0.01, 0, 0, 0]}],
                      "joints": [{"name": "ja", "type": "revolute", "parent": "world", "child": "a"},
                                 {"name": "jb", "type": "prismatic", "parent": "a", "child": "b",
                                  "axis": [1, 0, 0], "origin": {"xyz": [1.0, 0, 0]},
                                  "spring": {"k": 10.0, "c": 1.0}}],
                      "sites": [{"name": "sa", "body": "a", "pos": [0.5, 0, 0]},
                                {"name": "sb", "body": "b"}]},
            "equipment": [
                {"type": "spring-mass-damper", "name": "smd", "site": "sb", "mass": 0.2, "k": 100.0, "c": 2.0},
                {"type": "point-mass-spring", "name": "pms", "site": "sb", "mass": 0.1, "k": 50.0, "c": [1, 2, 3]},
                {"type": "pendulum", "name": "pen", "site": "sa", "mass": 0.3, "length": 0.4},
                {"type": "rigid-payload", "name": "box", "site": "sa", "mass": 0.7, "inertia": [1e-3, 1e-3, 1e-3]}]}


def problems_of(doc, tmp_path: Path | None = None) -> list[str]:
    """The problems of an invalid document (a dict, dumped to YAML, or YAML text); fails if it loads."""
    if tmp_path is None:
        with pytest.raises(InvalidModelError) as exc:
            scenario_from_dict(doc)
    else:
        path = tmp_path / "scenario.yaml"
        path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
        with pytest.raises(InvalidModelError) as exc:
            load_scenario(path)
    assert exc.value.problems, "an InvalidModelError must list its problems"
    return exc.value.problems


def has(problems: list[str], path: str | tuple[str, ...], fragment: str) -> bool:
    """Some problem is at key ``path`` (or one of several) and contains ``fragment``."""
    paths = (path,) if isinstance(path, str) else path
    return any(re.search(rf"(^|: ){re.escape(q)}: ", p) and fragment in p for p in problems for q in paths)


def expect(doc, path: str, fragment: str, tmp_path=None) -> list[str]:
    p = problems_of(doc, tmp_path)
    assert has(p, path, fragment), f"expected '{path}: ...{fragment}...' among\n" + "\n".join(p)
    return p


def edit(doc: dict, keys: tuple, value) -> dict:
    out = copy.deepcopy(doc)
    node = out
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    return out


# --- the examples and the thesis case ---------------------------------------------------------------
def test_examples_exist():
    names = {Path(f).name for f in EXAMPLES}
    assert {"two_link_smd.yaml", "four_link_two_items.yaml", "spatial_arm_mixed.yaml"} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=[Path(f).stem for f in EXAMPLES])
def test_every_example_loads(path):
    sc = load_scenario(path)
    assert sc.x0.shape == (sc.system.nx,) and sc.t_end > 0
    assert sc.source == path and sc.document.horizon.t_end == sc.t_end
    again = scenario_from_dict(sc.document.model_dump(mode="json"))  # the validated document is a scenario
    assert again.document == sc.document and np.array_equal(again.x0, sc.x0)
    assert again.system.coordinate_names == sc.system.coordinate_names


def test_two_link_example_is_the_builtin_case_exactly():
    """Same model, same x0, and a bit-identical simulation (the same numbers in the same CasADi graph)."""
    sc = load_scenario(ROOT / "examples/scenarios/two_link_smd.yaml")
    case = get_case("two-link-smd")
    assert np.array_equal(sc.x0, case.x0) and sc.t_end == case.t_end and sc.dt == 1e-3
    a, b = sc.system.model, case.system.model
    assert [x.name for x in a.bodies] == [x.name for x in b.bodies]
    for ba, bb in zip(a.bodies, b.bodies):
        assert ba.inertial.mass == bb.inertial.mass
        assert np.array_equal(ba.inertial.com, bb.inertial.com) and np.array_equal(ba.inertial.I_c, bb.inertial.I_c)
    for ja, jb in zip(a.joints, b.joints):
        assert (ja.name, ja.kind, ja.parent, ja.child) == (jb.name, jb.kind, jb.parent, jb.child)
        spring = (lambda s: None if s is None else (s.k, s.c, s.q0))
        assert spring(ja.spring) == spring(jb.spring) and (ja.lower, ja.upper) == (jb.lower, jb.upper)
        assert all(np.array_equal(getattr(ja, k), getattr(jb, k)) for k in ("axis", "p_PJ", "R_PJ"))
    assert np.array_equal(a.gravity, b.gravity)
    for method in ("reference", "rk4"):
        ta = simulate(sc.system, sc.x0, t_end=sc.t_end, dt=sc.dt, method=method)
        tb = simulate(case.system, case.x0, t_end=case.t_end, dt=1e-3, method=method)
        assert ta.names == tb.names
        assert all(np.array_equal(ta[n], tb[n]) for n in ta.names), method


def test_spatial_example_places_every_value():
    sc = load_scenario(ROOT / "examples/scenarios/spatial_arm_mixed.yaml")
    names = sc.system.coordinate_names
    assert names == ("yaw", "shoulder", "elbow", "sensor.x", "sensor.y", "sensor.z", "cable.phi", "cable.s")
    q, v = dict(zip(names, sc.x0[: sc.system.nq])), dict(zip(names, sc.x0[sc.system.nq:]))
    assert (q["shoulder"], q["elbow"], q["cable.phi"], v["yaw"]) == (-0.4, 0.8, 0.2, 0.5)
    assert sum(q.values()) == pytest.approx(0.6) and sum(v.values()) == 0.5  # everything else is 0
    # every mass made it in: 3 + 1.5 + 0.8 (arm) + 0.1 + 0.3 + 0.9 (equipment)
    assert sc.system.model.total_mass() == pytest.approx(6.6, abs=1e-12)
    assert {type(e).__name__ for e in sc.system.equipment} == {"PointMassSpring", "Pendulum", "RigidPayload"}


def test_both_tree_forms_of_inertia_and_rotation_agree():
    """Inertia as 3, 6 or 3x3 numbers and rotation as rpy or a matrix build the same model."""
    rpy = [0.3, -0.2, 1.1]
    R = rotation_rpy(rpy)
    d1, d2 = tree_doc(), tree_doc()
    d1["model"]["bodies"][1]["inertia"] = [0.02, 0.03, 0.04, 0.001, -0.002, 0.003]
    d2["model"]["bodies"][1]["inertia"] = [[0.02, 0.001, -0.002], [0.001, 0.03, 0.003], [-0.002, 0.003, 0.04]]
    d1["model"]["joints"][1]["origin"]["rpy"] = rpy
    d2["model"]["joints"][1]["origin"]["rotation"] = R.tolist()
    a, b = scenario_from_dict(d1).system.model, scenario_from_dict(d2).system.model
    assert np.array_equal(a.bodies[1].inertial.I_c, b.bodies[1].inertial.I_c)
    assert np.allclose(a.joints[1].R_PJ, b.joints[1].R_PJ, atol=1e-15)


def test_rpy_is_the_urdf_convention():
    """Independent reference: scipy's extrinsic x-y-z Euler angles are URDF's roll-pitch-yaw."""
    from scipy.spatial.transform import Rotation

    for rpy in ([0.3, -0.2, 1.1], [1.5, 0.4, -2.0], [0, 0, np.pi / 2]):
        assert np.allclose(rotation_rpy(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-14)


def test_document_order_does_not_matter():
    """Bodies and joints listed children-first build the same tree (parents first)."""
    d = tree_doc()
    d["model"]["bodies"].reverse()
    d["model"]["joints"].reverse()
    m = scenario_from_dict(d).system.primary
    assert [b.name for b in m.bodies] == ["a", "b"] and m.coordinate_names == ("ja", "jb")


def test_initial_state_by_name_per_item_and_global():
    d = tree_doc()
    d["initial_state"] = {"q": {"jb": 0.05, "pms.y": 0.01}, "v": {"ja": -1.0}}
    d["equipment"][2]["initial"] = {"q": {"phi": 0.3}, "v": {"phi": 2.0}}
    sc = scenario_from_dict(d)
    n = sc.system.nq
    idx = {c: i for i, c in enumerate(sc.system.coordinate_names)}
    expected = np.zeros(2 * n)
    for c, q in (("jb", 0.05), ("pms.y", 0.01), ("pen.phi", 0.3)):
        expected[idx[c]] = q
    expected[n + idx["ja"]], expected[n + idx["pen.phi"]] = -1.0, 2.0
    assert np.array_equal(sc.x0, expected)
    assert not sc.x0.flags.writeable


def test_yaml_number_literals_pyyaml_reads_as_strings(tmp_path):
    """PyYAML (YAML 1.1) reads `1e-3` as a string; it is accepted as the number it is."""
    text = yaml.safe_dump(chain_doc(), sort_keys=False).replace("dt: 0.01", "dt: 1e-2")
    assert "dt: 1e-2" in text
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert load_scenario(path).dt == 0.01


# --- invalid input: one test per class, each with its message -----------------------------------------
@given(mass=st.floats(max_value=0.0, allow_nan=False, allow_infinity=False), which=st.integers(0, 1))
@HYPO
def test_mass_not_positive(mass, which):
    expect(edit(tree_doc(), ("model", "bodies", which, "mass"), mass), f"model.bodies[{which}].mass",
           f"must be > 0, got {float(mass)}")
    expect(edit(chain_doc(), ("model", "planar_chain", "masses", which), mass),
           f"model.planar_chain.masses[{which}]", "must be > 0")
    expect(edit(tree_doc(), ("equipment", 1 + which, "mass"), mass), f"equipment[{1 + which}].mass", "must be > 0")


@pytest.mark.parametrize("inertia, fragment", [
    ([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], "inertia is not symmetric"),
    ([1, -2, 1], "not positive semi-definite"),
    ([1, 1, 3], "break the triangle inequality"),
    ([1, 1, 1, 2, 0, 0], "not positive semi-definite"),
])
def test_inertia_invalid(inertia, fragment):
    expect(edit(tree_doc(), ("model", "bodies", 1, "inertia"), inertia), "model.bodies[1].inertia", fragment)
    expect(edit(tree_doc(), ("equipment", 3, "inertia"), inertia), "equipment[3].inertia", fragment)


def test_inertia_wrong_shape():
    expect(edit(tree_doc(), ("model", "bodies", 0, "inertia"), [1, 2]), "model.bodies[0].inertia",
           "expected 3 numbers (diagonal), 6 numbers")


def test_zero_length_axis():
    expect(edit(tree_doc(), ("model", "joints", 1, "axis"), [0, 0, 0]), "model.joints[1].axis", "zero-length axis")
    expect(edit(tree_doc(), ("equipment", 0, "axis"), [0, 0, 0]), "equipment[0].axis", "zero-length axis")
    expect(edit(tree_doc(), ("equipment", 2, "axis"), [0, 0, 0]), "equipment[2].axis", "zero-length axis")


@given(bad=st.floats(max_value=-1e-300, min_value=-1e6), key=st.sampled_from(["k", "c"]))
@HYPO
def test_negative_stiffness_or_damping(bad, key):
    expect(edit(tree_doc(), ("model", "joints", 1, "spring", key), bad), f"model.joints[1].spring.{key}",
           f"must be >= 0, got {bad}")
    expect(edit(tree_doc(), ("equipment", 0, key), bad), f"equipment[0].{key}", "must be >= 0")
    expect(edit(tree_doc(), ("equipment", 1, key), [1.0, bad, 1.0]), f"equipment[1].{key}[1]", "must be >= 0")
    expect(edit(tree_doc(), ("equipment", 2, f"{key}_hinge"), bad), f"equipment[2].{key}_hinge", "must be >= 0")
    expect(edit(chain_doc(), ("model", "planar_chain", "damping"), [0.0, bad]),
           "model.planar_chain.damping[1]", "must be >= 0")


@pytest.mark.parametrize("where, path", [
    (("model", "bodies", 0, "mass"), "model.bodies[0].mass"),
    (("model", "bodies", 0, "com", 2), "model.bodies[0].com[2]"),
    (("model", "joints", 1, "origin", "xyz", 0), "model.joints[1].origin.xyz[0]"),
    (("model", "gravity", 2), "model.gravity[2]"),
    (("equipment", 0, "k"), "equipment[0].k"),
    (("equipment", 2, "length"), "equipment[2].length"),
    (("horizon", "t_end"), "horizon.t_end"),
    (("initial_state", "q", "ja"), "initial_state.q.ja"),
])
@pytest.mark.parametrize("value, shown", [(float("nan"), "nan"), (float("inf"), "inf"), (-float("inf"), "-inf")])
def test_non_finite_numbers_in_yaml(where, path, value, shown, tmp_path):
    doc = edit(tree_doc(), ("initial_state",), {"q": {"ja": 0.0}})
    text = yaml.safe_dump(edit(doc, where, value), sort_keys=False)
    assert (".nan" if shown == "nan" else ".inf") in text  # written as YAML's own .nan / .inf
    expect(text, path, f"non-finite number {shown}", tmp_path)


@pytest.mark.parametrize("section, index, fragment", [
    ("bodies", 1, "duplicate body name 'a'"),
    ("joints", 1, "duplicate joint name 'ja'"),
    ("sites", 1, "duplicate site name 'sa'"),
])
def test_duplicate_names(section, index, fragment):
    expect(edit(tree_doc(), ("model", section, index, "name"), tree_doc()["model"][section][0]["name"]),
           f"model.{section}[{index}].name", fragment)


def test_duplicate_equipment_name():
    expect(edit(tree_doc(), ("equipment", 2, "name"), "smd"), "equipment[2].name",
           "duplicate equipment name 'smd' (also equipment[0])")


def test_duplicate_names_in_planar_chain():
    d = edit(chain_doc(), ("model", "planar_chain", "joint_names"), ["q", "q"])
    expect(d, "model.planar_chain.joint_names[1]", "duplicate joint name 'q'")


def test_duplicate_yaml_key(tmp_path):
    text = yaml.safe_dump(chain_doc(), sort_keys=False).replace("name: chain\n", "name: chain\nname: again\n")
    p = expect(text, "name", "duplicate key 'name' (first on line 1)", tmp_path)
    assert any(q.startswith(f"{tmp_path / 'scenario.yaml'}:2: name:") for q in p)


def test_unknown_parent_and_child_bodies():
    p = expect(edit(tree_doc(), ("model", "joints", 1, "parent"), "aa"), "model.joints[1].parent",
               "no body 'aa' (use 'world' for the base); the bodies are a, b")
    assert len(p) == 1  # and no follow-on problems (the equipment on b, its initial state)
    expect(edit(tree_doc(), ("model", "joints", 1, "child"), "c"), "model.joints[1].child", "no body 'c'")


def test_unknown_site_body():
    expect(edit(tree_doc(), ("model", "sites", 1, "body"), "link9"), "model.sites[1].body",
           "no body 'link9'; the bodies are a, b")


def test_unknown_equipment_site_lists_the_sites(tmp_path):
    d = edit(chain_doc(), ("equipment", 0, "site"), "tip3")
    p = expect(d, "equipment[0].site", "no site 'tip3'; the sites are tip1 (on link1), tip2 (on link2)", tmp_path)
    line = yaml.safe_dump(d, sort_keys=False).splitlines().index("  site: tip3") + 1
    assert p == [f"{tmp_path / 'scenario.yaml'}:{line}: equipment[0].site: no site 'tip3'; "
                 f"the sites are tip1 (on link1), tip2 (on link2)"]
    expect(edit(chain_doc(), ("equipment", 0, "site"), "link2"), "equipment[0].site",
           "'link2' is a body, not a site; its sites are tip2")


def test_unknown_initial_coordinates():
    d = tree_doc()
    d["initial_state"] = {"q": {"jc": 1.0, "pen.s": 0.1}, "v": {"box.x": 1.0}}
    d["equipment"][0]["initial"] = {"v": {"x": 1.0}}
    p = problems_of(d)
    coords = "ja, jb, smd.r, pms.x, pms.y, pms.z, pen.phi"
    assert has(p, "initial_state.q.jc", f"no coordinate 'jc'; the coordinates are {coords}")
    assert has(p, 'initial_state.q["pen.s"]', "no coordinate 'pen.s'")  # only an elastic pendulum has s
    assert has(p, 'initial_state.v["box.x"]', "no coordinate 'box.x'")
    assert has(p, "equipment[0].initial.v.x", "spring-mass-damper 'smd' has no coordinate 'x'; its coordinates are r")
    assert len(p) == 4


def test_initial_state_given_twice_or_outside_limits():
    d = tree_doc()
    d["equipment"][0]["initial"] = {"q": {"r": 0.1}}
    d["initial_state"] = {"q": {"smd.r": 0.1, "jb": 2.0}}
    d["model"]["joints"][1]["limits"] = {"lower": -0.5, "upper": 0.5}
    p = problems_of(d)
    assert has(p, 'initial_state.q["smd.r"]', "also given as equipment[0].initial.q.r")
    assert has(p, "initial_state.q.jb", "2.0 is outside the joint limits [-0.5, 0.5]")


@pytest.mark.parametrize("keys, value, path, fragment", [
    (("model", "bodies", 0, "mass"), "heavy", "model.bodies[0].mass", "expected a number, got a string 'heavy'"),
    (("model", "bodies", 0, "mass"), True, "model.bodies[0].mass", "expected a number, got a boolean True"),
    (("model", "joints", 0, "type"), "hinge", "model.joints[0].type",
     "expected 'revolute', 'prismatic' or 'fixed', got a string 'hinge'"),
    (("model", "bodies", 0, "com"), [1, 2], "model.bodies[0].com", "expected 3 numbers, got 2"),
    (("model", "bodies", 0, "name"), "a.b", "model.bodies[0].name", "names may not contain '.'"),
    (("equipment", 0, "name"), "my smd", "equipment[0].name", "whitespace"),
    (("equipment", 0, "type"), "rocket", "equipment[0]", "unknown equipment type 'rocket'"),
    (("equipment",), {"a": 1}, "equipment", "expected a list, got a mapping"),
    (("equipment", 1, "dims"), 4, "equipment[1].dims", "expected 2 or 3, got an integer 4"),
    (("horizon", "dt"), 0.3, "horizon.dt", "t_end = 1.0 is not a whole multiple of dt = 0.3"),
    (("horizon", "t_end"), -1.0, "horizon.t_end", "must be > 0, got -1.0"),
])
def test_wrong_types_and_values(keys, value, path, fragment):
    expect(edit(tree_doc(), keys, value), path, fragment)


@pytest.mark.parametrize("keys, typo, hint", [
    (("model", "bodies", 0), "masss", "mass"), (("equipment", 2), "lenght", "length"),
    (("model", "joints", 1, "origin"), "xzy", "xyz"), ((), "horizn", "horizon"),
    (("model", "planar_chain"), "lenghts", "lengths"),
])
def test_unknown_keys_with_a_hint(keys, typo, hint):
    d = chain_doc() if "planar_chain" in keys else tree_doc()
    node = d
    for k in keys:
        node = node[k]
    node[typo] = 1.0
    path = ".".join(str(k) for k in keys)
    path = re.sub(r"\.(\d+)", r"[\1]", path)
    expect(d, f"{path}.{typo}" if path else typo, f"unknown key '{typo}' (did you mean '{hint}'?)")


def test_unknown_key_hint_by_meaning():
    expect(edit(chain_doc(), ("equipment", 0, "damping"), 3.0), "equipment[0].damping",
           "unknown key 'damping' (did you mean 'c'?)")


def test_an_item_with_a_schema_error_is_still_checked():
    """Its site and its coordinates are checked, beside the schema's complaint about another key."""
    d = edit(chain_doc(), ("equipment", 0, "site"), "tip3")
    d["equipment"][0]["c"] = float("nan")
    d["initial_state"]["q"]["smd.x"] = 0.01
    d["model"]["planar_chain"]["masses"][1] = -0.8
    p = problems_of(d)
    assert has(p, "equipment[0].c", "non-finite number nan") and has(p, "equipment[0].site", "no site 'tip3'")
    assert has(p, 'initial_state.q["smd.x"]', "no coordinate 'smd.x'; the coordinates are theta1, theta2, smd.r")
    assert has(p, "model.planar_chain.masses[1]", "must be > 0, got -0.8")
    assert len(p) == 4  # and not the rod inertia that follows from the negative mass


def test_missing_required_keys():
    d = tree_doc()
    del d["horizon"], d["model"]["bodies"][0]["mass"], d["equipment"][2]["length"]
    p = problems_of(d)
    for path in ("horizon", "model.bodies[0].mass", "equipment[2].length"):
        assert has(p, path, "missing required key")


@pytest.mark.parametrize("edit_args, path, fragment", [
    ((("model", "joints", 0, "type"), "fixed"), "model.joints[1].parent", None),  # valid: fixed root is fine
    ((("model", "joints", 1, "type"), "fixed"), "model.joints[1].spring", "a fixed joint has no coordinate"),
    ((("model", "joints", 1, "origin", "rpy"), [0, 0, 1]), None, None),
    ((("equipment", 2, "direction"), [0, 0, 2]), "equipment[2].direction", "parallel to the hinge axis"),
    ((("equipment", 2, "elastic"), True), "equipment[2].k_rod", "an elastic rod needs k_rod > 0"),
    ((("equipment", 2, "k_rod"), 5.0), "equipment[2].k_rod", "has no effect unless elastic: true"),
    ((("equipment", 1, "k"), [1.0, 2.0]), "equipment[1].k", "give one value or 3 (dims), got 2"),
    ((("model", "joints", 1, "origin", "rotation"), [[1, 0, 0], [0, 1, 0], [0, 0, 2]]),
     "model.joints[1].origin.rotation", "not a rotation matrix"),
    ((("model", "sites", 0, "rotation"), [[0, 1, 0], [1, 0, 0], [0, 0, 1]]), "model.sites[0].rotation",
     "not a rotation matrix"),
    ((("model", "joints", 1, "limits"), {"lower": 1.0, "upper": -1.0}), "model.joints[1].limits",
     "lower 1.0 > upper -1.0"),
    ((("model", "joints", 1, "effort_limit"), 0.0), "model.joints[1].effort_limit", "must be > 0"),
])
def test_other_value_checks(edit_args, path, fragment):
    d = edit(tree_doc(), *edit_args)
    if fragment is None:
        scenario_from_dict(d)  # these are valid
    else:
        expect(d, path, fragment)


def test_rpy_and_rotation_both_given():
    d = edit(tree_doc(), ("model", "sites", 0, "rpy"), [0, 0, 1])
    d["model"]["sites"][0]["rotation"] = np.eye(3).tolist()
    expect(d, "model.sites[0].rotation", "give rpy or rotation, not both")


def test_tree_structure():
    d = tree_doc()
    d["model"]["bodies"].append({"name": "c", "mass": 1.0})
    d["model"]["bodies"].append({"name": "world", "mass": 1.0})
    d["model"]["joints"].append({"name": "jc", "type": "revolute", "parent": "b", "child": "b"})
    d["model"]["joints"].append({"name": "jd", "type": "revolute", "parent": "a", "child": "b"})
    p = problems_of(d)
    assert has(p, "model.bodies[2]", "body 'c' has no joint (add a joint with child: c)")
    assert has(p, "model.bodies[3].name", "'world' is reserved for the base")
    assert has(p, "model.joints[2].parent", "joint 'jc' connects body 'b' to itself")
    assert has(p, "model.joints[3].child", "body 'b' already hangs from joint 'jb' (model.joints[1])")


def test_loop():
    d = tree_doc()
    d["model"]["joints"][0]["parent"] = "b"
    p = problems_of(d)
    assert has(p, "model.joints[0].parent", "body 'a' does not hang from world: its parents loop (a -> b -> a)")


def test_model_form():
    d = tree_doc()
    d["model"]["planar_chain"] = {"lengths": [1.0], "masses": [1.0]}
    expect(d, "model", "give either planar_chain or bodies and joints, not both")
    expect(edit(tree_doc(), ("model",), {"gravity": [0, 0, -1]}), "model", "needs a planar_chain, or bodies")
    expect(edit(chain_doc(), ("model", "planar_chain", "masses"), [1.0]), "model.planar_chain.masses",
           "1 masses for 2 lengths")
    expect(edit(chain_doc(), ("model", "planar_chain", "lengths"), [1.0, 0.0]), "model.planar_chain.lengths[1]",
           "must be > 0, got 0.0")


def test_yaml_syntax_error_gives_the_line(tmp_path):
    text = "name: x\nmodel:\n  planar_chain: {lengths: [1, 2}\n"
    p = problems_of(text, tmp_path)
    assert len(p) == 1 and p[0].startswith(f"{tmp_path / 'scenario.yaml'}:3:") and "YAML syntax error" in p[0]


def test_python_tags_are_refused_not_run(tmp_path):
    """safe_load only: a tag that would construct a Python object is an error, and nothing runs."""
    marker = tmp_path / "ran"
    text = f"name: !!python/object/apply:pathlib.Path.touch [!!python/object/apply:pathlib.Path ['{marker}']]\n"
    p = problems_of(text, tmp_path)
    assert len(p) == 1 and "YAML tag refused" in p[0] and "python/object" in p[0] and not marker.exists()


@pytest.mark.parametrize("text, fragment", [("", "got nothing (null)"), ("- 1\n- 2\n", "got a list"),
                                            ("just text\n", "got a string")])
def test_not_a_mapping(text, fragment, tmp_path):
    expect(text, "(document)", fragment, tmp_path)


def test_every_problem_at_once(tmp_path):
    """Schema errors and value errors from every section come together, each with its file and line."""
    d = tree_doc()
    d["model"]["bodies"][0]["mass"] = -1.0                # value
    d["model"]["bodies"][1]["com"] = "here"               # schema
    d["model"]["joints"][0]["axis"] = [0, 0, 0]           # check_model, mapped
    d["equipment"][0]["k"] = -5.0                         # value, beside a schema error in the same item:
    d["equipment"][0]["c"] = "lots"                       # schema
    d["equipment"][1]["site"] = "nowhere"                 # reference
    d["horizon"]["t_end"] = 0.0                           # value
    p = problems_of(d, tmp_path)
    wanted = [("model.bodies[0].mass", "must be > 0"), ("model.bodies[1].com", "expected a list"),
              ("model.joints[0].axis", "zero-length axis"), ("equipment[0].k", "must be >= 0"),
              ("equipment[0].c", "expected a number"), ("equipment[1].site", "no site 'nowhere'"),
              ("horizon.t_end", "must be > 0")]
    assert all(has(p, *w) for w in wanted) and len(p) == len(wanted), "\n".join(p)
    assert all(re.match(rf"{re.escape(str(tmp_path / 'scenario.yaml'))}:\d+: ", q) for q in p)
    lines = [int(q.split(":")[1]) for q in p]
    assert lines == sorted(lines)  # in document order


def test_nothing_is_built_before_validation_passes(monkeypatch):
    built = []
    monkeypatch.setattr(scenario_mod, "Model", lambda *a, **k: built.append("Model"))
    monkeypatch.setattr(scenario_mod, "assemble", lambda *a, **k: built.append("assemble"))
    monkeypatch.setattr(scenario_mod, "_BUILD", {t: (lambda *a, **k: built.append(t)) for t in scenario_mod._BUILD})
    problems_of(edit(tree_doc(), ("equipment", 3, "mass"), 0.0))
    assert built == []


# --- random scenarios -------------------------------------------------------------------------------
finite = st.floats(-2.0, 2.0, allow_nan=False, width=64)
pos = st.floats(0.05, 5.0)
nonneg = st.floats(0.0, 50.0)


@st.composite
def unit_ish(draw):
    v = draw(st.lists(finite, min_size=3, max_size=3))
    assume(np.linalg.norm(v) > 0.1)
    return v


@st.composite
def inertias(draw):
    a, b, c = draw(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3))
    d = [b + c, a + c, a + b]  # principal moments: the triangle inequality holds
    form = draw(st.sampled_from(["diag", "six", "matrix"]))
    if form == "diag":
        return d
    if form == "six":
        return d + [0.0, 0.0, 0.0]
    R = rotation_rpy(draw(st.lists(finite, min_size=3, max_size=3)))
    I = R @ np.diag(d) @ R.T
    return ((I + I.T) / 2).tolist()


@st.composite
def scenarios(draw):
    """A random valid tree scenario, with what its initial state should come out as."""
    n = draw(st.integers(1, 4))
    names = [f"b{i}" for i in range(n)]
    bodies, joints, coords = [], [], []
    for i, name in enumerate(names):
        bodies.append({"name": name, "mass": draw(pos), "com": draw(st.lists(finite, min_size=3, max_size=3)),
                       "inertia": draw(inertias())})
        kind = draw(st.sampled_from(["revolute", "prismatic", "fixed"]))
        j = {"name": f"j{i}", "type": kind, "parent": draw(st.sampled_from(["world"] + names[:i])),
             "child": name, "origin": {"xyz": draw(st.lists(finite, min_size=3, max_size=3))}}
        if draw(st.booleans()):
            j["origin"]["rpy"] = draw(st.lists(finite, min_size=3, max_size=3))
        if kind != "fixed":
            j["axis"] = draw(unit_ish())
            coords.append(j["name"])
            if draw(st.booleans()):
                j["spring"] = {"k": draw(nonneg), "c": draw(nonneg), "q0": draw(finite)}
            if draw(st.booleans()):
                j["limits"] = {"lower": -3.0, "upper": 3.0}
        joints.append(j)
    order = draw(st.permutations(range(n)))
    sites = [{"name": f"s{k}", "body": draw(st.sampled_from(names)), "pos": draw(st.lists(finite, min_size=3,
                                                                                        max_size=3))}
             for k in range(draw(st.integers(1, 3)))]
    equipment, eq_coords = [], []
    for k in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(["spring-mass-damper", "point-mass-spring", "pendulum", "rigid-payload"]))
        e = {"type": kind, "name": f"e{k}", "site": draw(st.sampled_from(sites))["name"], "mass": draw(pos)}
        if kind == "spring-mass-damper":
            e.update(k=draw(nonneg), c=draw(nonneg), r0=draw(finite), axis=draw(unit_ish()))
            own = ["r"]
        elif kind == "point-mass-spring":
            dims = draw(st.sampled_from([2, 3]))
            e.update(dims=dims, k=draw(st.one_of(nonneg, st.lists(nonneg, min_size=dims, max_size=dims))),
                     c=draw(nonneg))
            own = list("xyz"[:dims])
        elif kind == "pendulum":
            a, dvec = draw(unit_ish()), draw(unit_ish())
            assume(np.linalg.norm(np.cross(a, dvec)) > 0.1 * np.linalg.norm(a) * np.linalg.norm(dvec))
            e.update(length=draw(pos), axis=a, direction=dvec, c_hinge=draw(nonneg))
            own = ["phi"]
            if draw(st.booleans()):
                e.update(elastic=True, k_rod=draw(pos), c_rod=draw(nonneg))
                own.append("s")
        else:
            e.update(com=draw(st.lists(finite, min_size=3, max_size=3)), inertia=draw(inertias()))
            own = []
        equipment.append(e)
        eq_coords += [(e, c) for c in own]
    q, v = {}, {}
    initial = {"q": {}, "v": {}}
    for c in coords:
        for kind, target in (("q", q), ("v", v)):
            if draw(st.booleans()):
                initial[kind][c] = target[c] = draw(finite)
    for e, c in eq_coords:
        for kind, target in (("q", q), ("v", v)):
            if draw(st.booleans()):
                target[f"{e['name']}.{c}"] = val = draw(finite)
                if draw(st.booleans()):
                    e.setdefault("initial", {}).setdefault(kind, {})[c] = val
                else:
                    initial[kind][f"{e['name']}.{c}"] = val
    dt = draw(st.sampled_from([0.001, 0.01, 0.05]))
    doc = {"name": "random", "model": {"gravity": draw(st.lists(finite, min_size=3, max_size=3)),
                                       "bodies": [bodies[i] for i in order], "joints": [joints[i] for i in order],
                                       "sites": sites},
           "equipment": equipment, "initial_state": initial,
           "horizon": {"t_end": dt * draw(st.integers(1, 100)), "dt": dt}}
    return doc, q, v


@given(scenarios())
@HYPO
def test_random_scenarios_round_trip_and_build(case):
    doc, q, v = case
    sc = scenario_from_dict(yaml.safe_load(yaml.safe_dump(doc)))
    names = sc.system.coordinate_names
    n_primary = sum(j["type"] != "fixed" for j in doc["model"]["joints"])
    assert sc.system.primary.nq == n_primary and sc.system.nq == n_primary + sum(e.nq for e in sc.system.equipment)
    # each spec's coordinate names are those of the equipment type it builds
    expected = {f"{d.name}.{c}" for d in sc.document.equipment for c in d.coordinates()}
    assert expected == set(names[n_primary:])
    idx = {c: i for i, c in enumerate(names)}
    x = np.zeros(sc.system.nx)
    for c, val in q.items():
        x[idx[c]] = val
    for c, val in v.items():
        x[sc.system.nq + idx[c]] = val
    assert np.array_equal(sc.x0, x)
    total = sum(b["mass"] for b in doc["model"]["bodies"]) + sum(e["mass"] for e in doc["equipment"])
    assert sc.system.model.total_mass() == pytest.approx(total, rel=1e-14)
    # the validated document is itself a valid scenario, and gives the same one back
    again = scenario_from_dict(yaml.safe_load(yaml.safe_dump(sc.document.model_dump(mode="json"))))
    assert again.document == sc.document and np.array_equal(again.x0, sc.x0)
    assert again.system.coordinate_names == names


DEFECTS = ["mass", "inertia", "axis", "spring", "site", "duplicate", "nan", "key", "coordinate"]


@given(scenarios(), st.sampled_from(DEFECTS), st.data())
@HYPO
def test_random_scenarios_with_a_defect_are_refused(case, defect, data):
    """None of the invalid-input classes is accepted, wherever it sits in a random valid scenario."""
    doc = copy.deepcopy(case[0])
    bodies, joints = doc["model"]["bodies"], doc["model"]["joints"]
    i = data.draw(st.integers(0, len(bodies) - 1))
    moving = [k for k, j in enumerate(joints) if j["type"] != "fixed"]
    if defect == "mass":
        bodies[i]["mass"] = -data.draw(st.floats(0, 10))
        want = (f"model.bodies[{i}].mass", "must be > 0")
    elif defect == "inertia":
        bodies[i]["inertia"] = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        want = (f"model.bodies[{i}].inertia", "not symmetric")
    elif defect in ("axis", "spring"):
        assume(moving)
        k = data.draw(st.sampled_from(moving))
        if defect == "axis":
            joints[k]["axis"] = [0.0, 0.0, 0.0]
            want = (f"model.joints[{k}].axis", "zero-length axis")
        else:
            joints[k]["spring"] = {"k": -1.0}
            want = (f"model.joints[{k}].spring.k", "must be >= 0")
    elif defect == "site":
        assume(doc["equipment"])
        doc["equipment"][0]["site"] = "nowhere"
        want = ("equipment[0].site", "no site 'nowhere'; the sites are")
    elif defect == "duplicate":
        assume(len(joints) > 1)
        joints[1]["name"] = joints[0]["name"]  # reported at whichever comes second in the tree
        want = (("model.joints[0].name", "model.joints[1].name"), f"duplicate joint name '{joints[0]['name']}'")
    elif defect == "nan":
        bodies[i]["com"][1] = float("nan")
        want = (f"model.bodies[{i}].com[1]", "non-finite number nan")
    elif defect == "key":
        bodies[i]["colour"] = "red"
        want = (f"model.bodies[{i}].colour", "unknown key 'colour'")
    else:
        doc["initial_state"]["q"]["nothing"] = 1.0
        want = ("initial_state.q.nothing", "no coordinate 'nothing'")
    expect(yaml.safe_load(yaml.safe_dump(doc)), *want)


# --- the command line ---------------------------------------------------------------------------------
def test_cli_simulates_a_scenario_file_like_the_builtin_case(tmp_path):
    from typer.testing import CliRunner

    from equipoise.cli import app

    runner = CliRunner()
    a = runner.invoke(app, ["simulate", str(ROOT / "examples/scenarios/two_link_smd.yaml"), "--t-end", "0.2",
                            "--out", str(tmp_path / "file")])
    assert a.exit_code == 0, a.output
    b = runner.invoke(app, ["simulate", "two-link-smd", "--t-end", "0.2", "--out", str(tmp_path / "case")])
    assert b.exit_code == 0, b.output
    csv = (tmp_path / "file" / "trajectory.csv").read_text()
    assert csv.startswith("time,theta1,") and csv == (tmp_path / "case" / "trajectory.csv").read_text()
    assert (tmp_path / "file" / "summary.json").exists()


@pytest.mark.parametrize("text, fragment", [
    (None, "equipment[0].site: no site 'tip3'"),
    ("model: {planar_chain: {lengths: [1, 2}\n", "YAML syntax error"),
])
def test_cli_bad_scenario_exits_2_with_a_message(tmp_path, text, fragment):
    from typer.testing import CliRunner

    from equipoise.cli import app

    path = tmp_path / "bad.yaml"
    path.write_text(text or yaml.safe_dump(edit(chain_doc(), ("equipment", 0, "site"), "tip3")))
    r = CliRunner().invoke(app, ["simulate", str(path), "--out", str(tmp_path / "out")])
    out = " ".join(r.output.split())
    assert r.exit_code == 2 and "error:" in out and fragment in out, r.output
    assert "Traceback" not in r.output and not isinstance(r.exception, Exception)
    assert not (tmp_path / "out").exists()
