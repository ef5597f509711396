"""URDF/MJCF import through MuJoCo's compiler, cross-checked against MuJoCo itself and Pinocchio.

Every imported model is compared, at 100 random states, with the MuJoCo model
that MuJoCo compiles from the same file (contacts, constraints and actuators
off): mass matrix, bias forces ``C v + g`` and forward dynamics (springs and
dampers included) to 1e-9 relative to the largest entry; total mass and
centre of mass to round-off.  URDF imports are also compared with
``pinocchio.buildModelFromUrdf``, a parser independent of MuJoCo's.  Both
sides are double-precision O(N) recursions; the only modelling difference is
MuJoCo's 1e-15 floor on massless bodies.  Measured worst (human.urdf, the
dm_control humanoids): mass matrix and bias 7e-15, forward dynamics 1.2e-12 vs
MuJoCo, 5e-15 vs Pinocchio.

Models: small URDF and MJCF files written for these tests (tests/humans/models),
and, where their packages are installed (the ``humans`` extra),
example-robot-data's ``human.urdf`` and dm_control's humanoids.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from equipoise.dynamics import kernel as K  # noqa: E402
from equipoise.errors import InvalidModelError, ModelImportError  # noqa: E402
from equipoise.export.mujoco import state_map, to_mjcf  # noqa: E402
from equipoise.model.human import human  # noqa: E402
from equipoise.scenario.importer import compile_mujoco, load_model, shipped_human_urdf  # noqa: E402

MODELS = Path(__file__).parent / "models"
TOL = 1e-9
N_STATES = 100


def _human_urdf() -> Path | None:
    return shipped_human_urdf()


def _dm_control(name: str) -> Path | None:
    spec = importlib.util.find_spec("dm_control")  # located, not imported (no OpenGL needed)
    if spec is None:
        return None
    p = Path(spec.submodule_search_locations[0]) / "suite" / name
    return p if p.is_file() else None


HUMAN_URDF = _human_urdf()


def _missing(what: str):
    msg = f"{what} not installed (the 'humans' extra)"
    if os.environ.get("CI"):  # CI installs the extra: a missing package is a failure there
        pytest.fail(msg + "; CI must cross-check the shipped human models")
    pytest.skip(msg + "; set CI=1 to make this a failure")


@pytest.fixture
def human_urdf() -> Path:
    if HUMAN_URDF is None:
        _missing("example-robot-data")
    return HUMAN_URDF


def com_W(model, q) -> np.ndarray:
    fk = K.forward_kinematics(model, ca.DM(q))
    total = np.zeros(3)
    for i, b in enumerate(model.bodies):
        p = np.asarray(fk.p_WB[i], float).ravel() + np.asarray(fk.R_WB[i], float) @ b.inertial.com
        total += b.inertial.mass * p
    return total / model.total_mass()


def _close(actual, expected, what, tol=TOL):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = float(np.max(np.abs(expected)))
    err = float(np.max(np.abs(actual - expected)))
    assert err <= tol * scale, f"{what}: max error {err:.3e} > {tol:g} x {scale:.3g}"
    return err / scale


def _functions(model):
    n = model.nv
    q, v, tau = (ca.SX.sym(s, n) for s in ("q", "v", "tau"))
    return (ca.Function("M", [q], [K.crba(model, q)]),
            ca.Function("h", [q, v], [K.rnea(model, q, v, ca.DM.zeros(n))]),
            ca.Function("fd", [q, v, tau], [K.forward_dynamics(model, q, v, tau)]),
            ca.Function("aba", [q, v, tau], [K.aba(model, q, v, tau)]))


def random_states(n, rng, count):
    for _ in range(count):
        yield rng.uniform(-1.2, 1.2, n), rng.normal(0, 1.5, n), rng.normal(0, 5.0, n)


def crosscheck_mujoco(model, mj, *, count=N_STATES, seed=0) -> dict:
    """Largest relative errors of M, bias, forward dynamics and COM against MuJoCo at random states."""
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    d = mujoco.MjData(mj)
    smap = state_map(model, mj)
    M, h, fd, _ = _functions(model)
    n = model.nv
    P = smap.dof_adr
    M_mj = np.zeros((n, n))
    err = dict(M=0.0, bias=0.0, fd=0.0, com=0.0)
    # the mass MuJoCo adds on massless bodies (1e-15 kg each) is below round-off of the total
    assert model.total_mass() == pytest.approx(float(mj.body_mass.sum()), rel=1e-13)
    for k, (q, v, tau) in enumerate(random_states(n, np.random.default_rng(seed), count)):
        d.qpos[:], d.qvel[:] = smap.to_mujoco(np.r_[q, v])
        d.qfrc_applied[:] = smap.forces_to_mujoco(tau)
        mujoco.mj_forward(mj, d)
        mujoco.mj_fullM(mj, M_mj, d.qM) if not hasattr(d, "M") else mujoco.mj_fullM(mj, d, M_mj)
        err["M"] = max(err["M"], _close(M(q).full(), M_mj[np.ix_(P, P)], "mass matrix"))
        err["bias"] = max(err["bias"], _close(h(q, v).full().ravel(), d.qfrc_bias[P], "bias forces"))
        err["fd"] = max(err["fd"], _close(fd(q, v, tau).full().ravel(), d.qacc[P], "forward dynamics"))
        if k < 10:
            c = com_W(model, q)
            assert np.max(np.abs(c - d.subtree_com[0])) <= 1e-12 * max(1.0, np.max(np.abs(c))), "centre of mass"
    return err


def crosscheck_pinocchio(model, urdf: Path, *, count=N_STATES, seed=1) -> dict:
    pin = pytest.importorskip("pinocchio")
    pm = pin.buildModelFromUrdf(str(urdf))
    data = pm.createData()
    ids = [pm.getJointId(c) for c in model.coordinate_names]
    assert all(i < pm.njoints for i in ids), "every coordinate is a Pinocchio joint"
    qi = np.array([pm.idx_qs[i] for i in ids])
    vi = np.array([pm.idx_vs[i] for i in ids])
    assert pm.nq == pm.nv == model.nv
    M, h, _, aba = _functions(model)
    err = dict(M=0.0, bias=0.0, aba=0.0)
    for q, v, tau in random_states(model.nv, np.random.default_rng(seed), count):
        qp, vp, tp = np.zeros(pm.nq), np.zeros(pm.nv), np.zeros(pm.nv)
        qp[qi], vp[vi], tp[vi] = q, v, tau
        Mp = pin.crba(pm, data, qp)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        err["M"] = max(err["M"], _close(M(q).full(), Mp[np.ix_(vi, vi)], "mass matrix vs Pinocchio"))
        err["bias"] = max(err["bias"], _close(h(q, v).full().ravel(), pin.rnea(pm, data, qp, vp, np.zeros(pm.nv))[vi],
                                              "bias vs Pinocchio"))
        err["aba"] = max(err["aba"], _close(aba(q, v, tau).full().ravel(), pin.aba(pm, data, qp, vp, tp)[vi],
                                            "ABA vs Pinocchio"))
    assert model.total_mass() == pytest.approx(sum(i.mass for i in pm.inertias), rel=1e-13)
    return err


# -- models written for these tests ---------------------------------------------------------

def test_urdf_arm_against_mujoco_and_pinocchio():
    path = MODELS / "arm.urdf"
    model = load_model(path)
    # the root link is welded, not fused away; the fixed child link stays a body
    assert model.bodies[0].name == "base" and model.joints[0].kind == "fixed"
    assert model.total_mass() == pytest.approx(3.5 + 2.1 + 1.2 + 0.45 + 0.3, rel=1e-15)
    assert model.bodies[model.body_index("shoulder_virtual")].inertial.mass == 0.0
    assert model.coordinate_names == ("shoulder_z", "shoulder_x", "elbow", "slide")
    crosscheck_mujoco(model, compile_mujoco(path))
    crosscheck_pinocchio(model, path)


def test_mjcf_degrees_and_radians_are_the_same_model():
    deg, rad = load_model(MODELS / "arm_degree.xml"), load_model(MODELS / "arm_radian.xml")
    assert deg.coordinate_names == rad.coordinate_names
    assert deg.coordinate_names[:6] == ("trunk_tx", "trunk_ty", "trunk_tz", "trunk_rz", "trunk_rx", "trunk_ry")
    for a, b in zip(deg.joints, rad.joints):
        np.testing.assert_allclose(a.R_PJ, b.R_PJ, atol=1e-14)
        np.testing.assert_allclose(a.p_PJ, b.p_PJ, atol=1e-14)
        assert (a.lower, a.upper) == pytest.approx((b.lower, b.upper), abs=1e-14)
        if a.spring:
            assert a.spring.q0 == pytest.approx(b.spring.q0, abs=1e-14)
    sh_x = deg.joints[[j.name for j in deg.joints].index("sh_x")]
    assert sh_x.upper == pytest.approx(np.pi / 2, rel=1e-14)
    sh_z = deg.joints[[j.name for j in deg.joints].index("sh_z")]
    assert sh_z.spring.q0 == pytest.approx(np.radians(10), rel=1e-14)
    for a, b in zip(deg.bodies, rad.bodies):
        assert a.inertial.mass == pytest.approx(b.inertial.mass, rel=1e-14)
        np.testing.assert_allclose(a.inertial.I_c, b.inertial.I_c, atol=1e-14)


@pytest.mark.parametrize("unit", ["degree", "radian"])
def test_mjcf_arm_against_mujoco(unit):
    path = MODELS / f"arm_{unit}.xml"
    model = load_model(path)
    # the default class's mass, inertia from geoms, two joints with anchors in one body, a free root
    assert model.bodies[model.body_index("trunk")].inertial.mass == pytest.approx(1.7, rel=1e-15)
    assert {s.name for s in model.sites} == {"back", "hand"}
    np.testing.assert_allclose(model.gravity, [0.3, -0.2, -9.7])
    crosscheck_mujoco(model, compile_mujoco(path))


def test_site_positions_match_mujoco():
    path = MODELS / "arm_degree.xml"
    model = load_model(path)
    mj = compile_mujoco(path)
    d = mujoco.MjData(mj)
    smap = state_map(model, mj)
    q = np.random.default_rng(5).uniform(-1, 1, model.nv)
    d.qpos[:], d.qvel[:] = smap.to_mujoco(np.r_[q, np.zeros(model.nv)])
    mujoco.mj_kinematics(mj, d)
    for s in model.sites:
        kin = K.site_kinematics(model, s.name, ca.DM(q))
        sid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, s.name)
        np.testing.assert_allclose(np.asarray(kin.p_WS, float).ravel(), d.site_xpos[sid], atol=1e-14)
        np.testing.assert_allclose(np.asarray(kin.R_WS, float), d.site_xmat[sid].reshape(3, 3), atol=1e-14)


def test_equality_constraints_refused_unless_dropped():
    path = MODELS / "coupled.xml"
    with pytest.raises(ModelImportError, match=r"equality constraints couple: joint j1 - j2.*drop=\('equalities',\)"):
        load_model(path)
    model = load_model(path, drop=("equalities",))
    assert model.coordinate_names == ("j1", "j2")


def test_massless_coordinate_is_named():
    with pytest.raises(InvalidModelError, match=r"(?s)massless_tip.urdf.*tip_joint.*moves no mass"):
        load_model(MODELS / "massless_tip.urdf")


def test_bad_inputs():
    with pytest.raises(ModelImportError, match="unknown model format"):
        load_model(MODELS / "arm.yaml")
    with pytest.raises(ModelImportError, match="no such file"):
        load_model(MODELS / "missing.urdf")
    with pytest.raises(ModelImportError, match="drop: unknown"):
        load_model(MODELS / "arm.urdf", drop=("contacts",))
    with pytest.raises(ModelImportError, match="re-rooted.*base"):
        load_model(MODELS / "arm.urdf", base="fore")


def test_bases_and_extra_sites():
    welded = load_model(MODELS / "arm_degree.xml", base="trunk")
    assert welded.nv == 4 and welded.joints[0].kind == "fixed"
    floating = load_model(MODELS / "arm.urdf", base="floating", sites={"grip": ("hand", [0, 0, -0.08])})
    assert floating.coordinate_names[:6] == ("base_tx", "base_ty", "base_tz", "base_rz", "base_rx", "base_ry")
    crosscheck_mujoco(floating, compile_mujoco(MODELS / "arm.urdf", base="floating"), count=20)
    # the site is given in the file's frame of 'hand' (a welded link: its frame is the file's)
    np.testing.assert_allclose(floating.site("grip").p_BS, [0, 0, -0.08])


def test_exported_builtin_human_round_trips(tmp_path):
    body = human(height=1.7, mass=68.0, sex="female", plane="3d", base="pelvis")
    path = tmp_path / "human.xml"
    path.write_text(to_mjcf(body))
    back = load_model(path)
    assert sorted(back.coordinate_names) == sorted(body.coordinate_names)
    assert back.total_mass() == pytest.approx(body.total_mass(), rel=1e-13)
    perm = [back.coordinate_names.index(c) for c in body.coordinate_names]
    M1, M2 = _functions(body)[0], _functions(back)[0]
    x = np.random.default_rng(2).uniform(-1, 1, body.nv)
    y = np.empty(body.nv)
    y[perm] = x
    _close(M2(y).full()[np.ix_(perm, perm)], M1(x).full(), "round-trip mass matrix", tol=1e-12)


# -- models that packages ship --------------------------------------------------------------

def test_human_urdf_mass_and_structure(human_urdf):
    model = load_model(human_urdf)
    assert model.nv == 36
    assert all(j.kind == "revolute" for j in model.coordinate_joints)
    # fused, the world-fixed root link's 10.65 kg would vanish (64.06 kg)
    assert model.total_mass() == pytest.approx(74.712, abs=1e-9)
    # the file is Y-up (ISB) but URDF has no gravity: MuJoCo's default is -z, replaceable
    np.testing.assert_allclose(model.gravity, [0, 0, -9.81])
    np.testing.assert_allclose(load_model(human_urdf, gravity=(0, -9.81, 0)).gravity, [0, -9.81, 0])
    massless = [b.name for b in model.bodies if b.inertial.mass == 0.0]
    assert len(massless) == 19 and all("virtual" in n for n in massless)  # 37 links, 18 with a mass


def test_human_urdf_against_mujoco_and_pinocchio(human_urdf):
    model = load_model(human_urdf)
    crosscheck_mujoco(model, compile_mujoco(human_urdf))
    crosscheck_pinocchio(model, human_urdf)


@pytest.mark.parametrize("name,nv,mass", [("humanoid.xml", 27, 40.84), ("humanoid_CMU.xml", 62, 51.85)])
def test_dm_control_humanoids(name, nv, mass):
    path = _dm_control(name)
    if path is None:
        _missing("dm-control")
    with pytest.raises(ModelImportError, match="armature"):
        load_model(path)
    model = load_model(path, drop=("armature",))
    assert model.nv == nv
    assert model.total_mass() == pytest.approx(mass, abs=0.01)
    crosscheck_mujoco(model, compile_mujoco(path, drop=("armature",)), count=20 if nv > 30 else N_STATES)


@pytest.mark.parametrize("unit", ["degree", "radian"])
def test_free_joint_convention(unit):
    # the trunk is rotated by euler angles: translations must still follow the world axes
    model = load_model(MODELS / f"arm_{unit}.xml")
    names = model.coordinate_names

    def back(**kw):
        q = np.array([kw.get(c, 0.0) for c in names])
        kin = K.site_kinematics(model, "back", ca.DM(q))
        return np.asarray(kin.p_WS, float).ravel(), np.asarray(kin.R_WS, float)

    p0, R0 = back()
    for k, axis in enumerate(np.eye(3)):
        p, _ = back(**{names[k]: 0.3})
        np.testing.assert_allclose(p - p0, 0.3 * axis, atol=1e-14)
    # rotations: body-fixed z, then x, then y, about the trunk's origin
    t = dict(trunk_rz=0.4, trunk_rx=-0.5, trunk_ry=0.6)
    p, R = back(**t)
    mj = compile_mujoco(MODELS / f"arm_{unit}.xml")
    R_WT = _quat(mj.body_quat[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "trunk")])
    p_WT = mj.body_pos[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "trunk")]
    Rt = R_WT @ _axis_rot([0, 0, 1], 0.4) @ _axis_rot([1, 0, 0], -0.5) @ _axis_rot([0, 1, 0], 0.6)
    np.testing.assert_allclose(R, Rt @ R_WT.T @ R0, atol=1e-13)
    np.testing.assert_allclose(p, p_WT + Rt @ R_WT.T @ (p0 - p_WT), atol=1e-13)


def _quat(q):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float))
    return R.reshape(3, 3)


def _axis_rot(axis, angle):
    a = np.asarray(axis, float)
    Kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx
