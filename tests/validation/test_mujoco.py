"""MuJoCo cross-check of the monolithic reference.

The same :class:`~equipoise.model.Model` (an assembled ``System.model``, with
its equipment grafted on) is exported to MJCF by
:mod:`equipoise.export.mujoco` and run by MuJoCo, whose kinematics, mass
matrix (CRB), bias forces (RNE) and integrator are its own.  Two kinds of
check:

* **instantaneous** (sharp, cheap): at random states and inputs, MuJoCo's
  ``qacc`` (``mj_forward``) against equipoise's forward dynamics, plus the
  mass matrix, the energies, the site poses and the equipment wrenches
  (MuJoCo ``cfrc_int``) against ``SystemFunctions.outputs``;
* **trajectories**: MuJoCo RK4 at a fixed step against
  ``simulate(..., method="reference")`` (CVODES, rtol 1e-10).

Two MuJoCo builds of each system: ``exported`` is :func:`to_mjcf` of the
assembled tree; ``independent`` exports only the primary and writes every
item of equipment in MJCF from its parameters (not from ``subtree()``),
grafted at its site by MuJoCo's own ``<frame>`` composition, so that the
subtree definitions and :func:`~equipoise.system.assembly.assemble` are checked too.

Tolerances (measured figures in docs/validation-mujoco.md;
``python tests/validation/test_mujoco.py`` prints them)
----------------------------------------------------------------------
* Accelerations and wrenches ``1e-10 · max(1, |value|)``: both sides are
  direct evaluations in double precision (round-off ~1e-14 here); the
  export's inertia floor (mjMINVAL = 1e-15 on point masses, massless bodies
  and thin rods) changes them by ≤ 5e-12, in proportion to the floor
  (:func:`test_residual_is_the_floor`).  Measured ≤ 4.5e-12.
* Mass matrix 1e-12 kg·m², energies 1e-11 J, site poses 1e-13: round-off
  plus the floor (measured ≤ 2e-14, ≤ 1e-13, ≤ 1.1e-15).
* Trajectories ``1e-6`` rad and ``1e-7`` m (the required accuracy), velocities
  ``1e-5`` rad/s and m/s (the position bound times the fastest frequency,
  ~70 rad/s for the thesis's spring-mass-damper).  MuJoCo steps RK4 at
  ``1e-4`` s: with ``ω h ≤ 0.01`` its error is far below the reference's,
  halving the step changes the result by < 1e-12; a 3 s run takes ~0.2 s.
  What is left is the CVODES reference tolerance (rtol 1e-10), amplified by
  the motion's sensitivity: worst 1.4e-8 rad (two-link horizontal), falling
  30-100× at rtol 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import xml.etree.ElementTree as ET  # noqa: E402

import casadi as ca  # noqa: E402

from equipoise import (Pendulum, PointMassSpring, RigidPayload, SpringMassDamper, assemble,  # noqa: E402
                       planar_chain, simulate)
from equipoise.cases import get_case  # noqa: E402
from equipoise.dynamics import kernel as K  # noqa: E402
from equipoise.export.mujoco import (MJ_MINVAL, load, quat_from_matrix, simulate_mujoco,  # noqa: E402
                                     state_map, subtree_wrench, to_mjcf)
from equipoise.system.monolithic import SystemFunctions  # noqa: E402
from shared_models import every_equipment, rot, spatial_arm  # noqa: E402

ACC_RTOL = 1e-10
POS_TOL = {"rad": 1e-6, "m": 1e-7}
VEL_TOL = {"rad/s": 1e-5, "m/s": 1e-5}
MJ_STEP = 1e-4


# -- models ---------------------------------------------------------------------------------



EQUIPMENT = {e.name: e for e in every_equipment()}


def planar_four_link():
    """A 4-link planar chain with a spring-mass-damper on link 2 and a pendulum on link 4."""
    prim = planar_chain([0.5, 0.4, 0.35, 0.3], [1.0, 0.8, 0.6, 0.4], name="four-link",
                        damping=[0.05, 0.02, 0.0, 0.01])
    return assemble(prim, [
        SpringMassDamper("smd", "tip2", mass=0.2, k=1000.0, c=30.0),
        Pendulum("pend", "tip4", mass=0.15, length=0.2, c_hinge=0.01),
    ])


# -- an independent MuJoCo build of the equipment -------------------------------------------

def _quat(R) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, float).reshape(9))
    return q


def _text(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def _mj_inertial(body, mass, com=(0.0, 0.0, 0.0), I_c=None):
    """A point mass gets MuJoCo's least inertia (mjMINVAL); anything else its full inertia."""
    if I_c is None:
        ET.SubElement(body, "inertial", pos=_text(com), mass=_text(mass), diaginertia=_text([MJ_MINVAL] * 3))
    else:
        I = np.asarray(I_c, float)
        ET.SubElement(body, "inertial", pos=_text(com), mass=_text(mass),
                      fullinertia=_text([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))


def _mj_joint(body, name, kind, axis, k=0.0, c=0.0, ref=0.0):
    ET.SubElement(body, "joint", name=name, type=kind, axis=_text(axis), stiffness=_text(k),
                  damping=_text(c), springref=_text(ref))


def _mj_equipment(frame, e) -> str:
    """Item ``e`` written in MJCF from its parameters alone (not from ``e.subtree()``); returns its body."""
    body = ET.SubElement(frame, "body", name=f"{e.name}.body")
    if isinstance(e, SpringMassDamper):
        _mj_joint(body, f"{e.name}.r", "slide", e.axis, e.k, e.c, e.r0)
        _mj_inertial(body, e.mass)
    elif isinstance(e, PointMassSpring):
        # one body, dims slide joints along the site axes, offset by the rest position
        frame.remove(body)
        body = ET.SubElement(ET.SubElement(frame, "frame", pos=_text(e.rest)), "body", name=f"{e.name}.body")
        for i, lab in enumerate("xyz"[: e.dims]):
            _mj_joint(body, f"{e.name}.{lab}", "slide", np.eye(3)[i], e.k[i], e.c[i])
        _mj_inertial(body, e.mass)
    elif isinstance(e, Pendulum):
        # hinge, then (elastic) a slide along the rotated rod: the bob is at R(phi) (L + s) d
        _mj_joint(body, f"{e.name}.phi", "hinge", e.axis, e.k_hinge, e.c_hinge, e.phi0)
        if e.elastic:
            _mj_joint(body, f"{e.name}.s", "slide", e.direction, e.k_rod, e.c_rod)
        _mj_inertial(body, e.mass, e.length * e.direction)
    elif isinstance(e, RigidPayload):
        _mj_inertial(body, e.mass, e.com, e.I_c if np.linalg.eigvalsh(e.I_c)[0] >= 1e-14 else None)
    else:
        raise TypeError(f"no MuJoCo build for {type(e).__name__}")
    return body.get("name")


def independent_build(system, *, timestep=MJ_STEP):
    """The primary exported, each item written by hand and grafted at its site by MuJoCo's frames.

    This does not use ``assemble`` or ``Equipment.subtree``: MuJoCo composes the
    site placement, and the equipment's joints come from its parameters.
    Returns ``(MjModel, {item: [root bodies]})``.
    """
    root = ET.fromstring(to_mjcf(system.primary, timestep=timestep))
    bodies = {b.get("name"): b for b in root.iter("body")}
    roots = {}
    for e in system.equipment:
        site = system.primary.site(e.site)
        frame = ET.SubElement(bodies[site.body], "frame", pos=_text(site.p_BS), quat=_text(_quat(site.R_BS)))
        roots[e.name] = [_mj_equipment(frame, e)]
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode")), roots


def exported_build(system):
    """``to_mjcf`` of the assembled tree; ``(MjModel, {item: [root bodies]})``."""
    roots = {}
    for e in system.equipment:
        prefix = e.name + "."
        roots[e.name] = [j.child for j in system.model.joints
                         if j.child.startswith(prefix) and not (j.parent or "").startswith(prefix)]
    return load(system.model, timestep=MJ_STEP), roots


BUILDS = {"exported": exported_build, "independent": independent_build}


# -- comparisons ----------------------------------------------------------------------------

def random_states(system, rng, count):
    """``count`` pairs (x, tau): revolute angles in [-π, π], prismatic offsets in ±5 cm,
    velocities ~N(0, 1) (rad/s) and ~N(0, 0.3) (m/s), primary inputs ~N(0, 2)."""
    out = []
    rev = np.array([j.kind == "revolute" for j in system.model.coordinate_joints])
    for _ in range(count):
        q = np.where(rev, rng.uniform(-np.pi, np.pi, rev.size), rng.uniform(-0.05, 0.05, rev.size))
        v = np.where(rev, rng.normal(0, 1.0, rev.size), rng.normal(0, 0.3, rev.size))
        out.append((np.concatenate([q, v]), rng.normal(0, 2.0, system.primary.nq)))
    return out


def instantaneous_errors(system, build, *, seed, count=5):
    """Largest differences MuJoCo vs equipoise at random states (accelerations and wrenches
    relative to ``max(1, |value|)``, the rest absolute)."""
    fns = SystemFunctions(system)
    model = system.model
    m, roots = build(system)
    d = mujoco.MjData(m)
    smap = state_map(model, m)
    n = model.nq
    qs = ca.SX.sym("q", n)
    crba = ca.Function("M", [qs], [K.crba(model, qs)])
    M_mj = np.zeros((n, n))
    err = dict(acc=0.0, wrench=0.0, mass_matrix=0.0, energy=0.0, site_pos=0.0, site_rot=0.0)
    for x, tau in random_states(system, np.random.default_rng(seed), count):
        d.qpos[:], d.qvel[:] = smap.to_mujoco(x)
        d.qfrc_applied[:] = smap.forces_to_mujoco(np.r_[tau, np.zeros(n - tau.size)])
        mujoco.mj_forward(m, d)
        mujoco.mj_rnePostConstraint(m, d)
        a_eq, wr_eq = (o.full().ravel() for o in fns.outputs(x, tau))
        a_mj = smap.velocities_from_mujoco(d.qacc)
        err["acc"] = max(err["acc"], float(np.max(np.abs(a_mj - a_eq) / np.maximum(1.0, np.abs(a_eq)))))
        mujoco.mj_fullM(m, d, M_mj)
        P = smap.dof_adr
        err["mass_matrix"] = max(err["mass_matrix"], float(np.max(np.abs(M_mj[np.ix_(P, P)] - crba(x[:n]).full()))))
        T, V, _ = (float(o) for o in fns.energy(x))
        err["energy"] = max(err["energy"], abs(float(d.energy[1]) - T), abs(float(d.energy[0]) - V))
        for s in model.sites:
            kin = K.site_kinematics(model, s.name, ca.DM(x[:n]))
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s.name)
            err["site_pos"] = max(err["site_pos"], float(np.max(np.abs(d.site_xpos[sid] - kin.p_WS.full().ravel()))))
            err["site_rot"] = max(err["site_rot"], float(np.max(np.abs(
                d.site_xmat[sid].reshape(3, 3) - kin.R_WS.full()))))
        for k, e in enumerate(system.equipment):
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, e.site)
            w_mj = subtree_wrench(m, d, roots[e.name], d.site_xpos[sid])
            w_eq = wr_eq[6 * k:6 * k + 6]
            err["wrench"] = max(err["wrench"], float(np.max(np.abs(w_mj - w_eq) / np.maximum(1.0, np.abs(w_eq)))))
    return err


def trajectory_errors(system, x0, *, t_end, dt=0.01, tau=None, build=independent_build, rtol=1e-10):
    """Max |MuJoCo - reference| per column over the run, with the column's unit."""
    ref = simulate(system, x0, t_end=t_end, dt=dt, tau=tau, rtol=rtol, atol=rtol * 1e-2)
    m, _ = build(system)
    tau_full = None if tau is None else np.r_[tau, np.zeros(system.nq - system.primary.nq)]
    mj = simulate_mujoco(m, state_map(system.model, m), x0, t_end=t_end, dt=dt, tau=tau_full)
    assert np.allclose(mj.time, ref.time, rtol=0, atol=1e-12)
    return {c: (float(np.max(np.abs(mj[c] - ref[c]))), mj.units[c]) for c in mj.names}


def assert_trajectories_agree(errors):
    bad = {c: e for c, (e, u) in errors.items() if e > {**POS_TOL, **VEL_TOL}[u]}
    assert not bad, f"MuJoCo and the reference disagree: {bad}"


# -- the export itself ---------------------------------------------------------------------

def test_quaternion_round_trip():
    """``quat_from_matrix`` against MuJoCo's own ``mju_quat2Mat`` on random rotations (incl. near π)."""
    rng = np.random.default_rng(0)
    for angle in [*rng.uniform(-np.pi, np.pi, 20), np.pi, np.pi - 1e-9, 0.0]:
        R = rot(rng.normal(size=3), angle)
        back = np.empty(9)
        mujoco.mju_quat2Mat(back, quat_from_matrix(R))
        assert np.max(np.abs(back.reshape(3, 3) - R)) < 1e-14


def test_state_map_pairs_coordinates_by_name():
    """MuJoCo orders joints depth-first, equipoise by body: the map must undo the difference."""
    system = planar_four_link()
    m = load(system.model)
    smap = state_map(system.model, m)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    assert names != list(system.coordinate_names)  # the orders really differ here
    x = np.arange(2.0 * system.nq)
    qpos, qvel = smap.to_mujoco(x)
    for i, c in enumerate(system.coordinate_names):
        assert qpos[names.index(c)] == x[i] and qvel[names.index(c)] == x[system.nq + i]
    assert np.array_equal(smap.from_mujoco(qpos, qvel), x)


def test_floor_is_reported_and_only_where_needed():
    """Point masses and thin rods are floored (and named in the MJCF); full inertias are untouched."""
    system = assemble(spatial_arm(), [EQUIPMENT["smd"]])
    text = to_mjcf(system.model)
    comment = text.split("-->")[0]
    assert "smd.mass" in comment and "upper" not in comment
    m = load(system.model)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "upper")
    assert np.allclose(np.sort(m.body_inertia[b]), [0.01, 0.04, 0.045], rtol=1e-14, atol=0)


def test_export_refuses_what_mujoco_cannot_take():
    model = planar_chain([1.0], [1.0])
    with pytest.raises(ValueError, match="integrator"):
        to_mjcf(model, integrator="rk4")
    with pytest.raises(ValueError, match="mjMINVAL"):
        to_mjcf(model, min_inertia=1e-16)
    with pytest.raises(ValueError, match="world"):
        to_mjcf(planar_chain([1.0], [1.0], body_names=["world"]))
    with pytest.raises(ValueError, match="symbolic"):
        to_mjcf(model.with_symbolic({("mass", "link1"): ca.SX.sym("m")}))
    with pytest.raises(ValueError, match="theta2"):
        state_map(planar_chain([1.0, 1.0], [1.0, 1.0]), load(model))


def test_residual_is_the_floor():
    """The remaining acceleration difference is the export's inertia floor: it scales with it."""
    system = assemble(spatial_arm(), every_equipment())

    def coarse(sysm):
        return load(sysm.model, timestep=MJ_STEP, min_inertia=1e-12), exported_build(sysm)[1]
    fine = instantaneous_errors(system, exported_build, seed=4, count=2)["acc"]
    assert instantaneous_errors(system, coarse, seed=4, count=2)["acc"] > 100 * fine


# -- instantaneous dynamics ------------------------------------------------------------------

def _assert_instantaneous(err):
    assert err["acc"] < ACC_RTOL, err
    assert err["wrench"] < ACC_RTOL, err
    assert err["mass_matrix"] < 1e-12, err   # kg·m²: round-off on O(1) entries, plus the 1e-15 floor
    assert err["energy"] < 1e-11, err        # J
    assert err["site_pos"] < 1e-13 and err["site_rot"] < 1e-13, err


@pytest.mark.parametrize("build", list(BUILDS))
def test_two_link_smd_accelerations(build):
    """The thesis's model (the three variants differ only in the initial state)."""
    _assert_instantaneous(instantaneous_errors(get_case("two-link-smd").system, BUILDS[build], seed=1))


@pytest.mark.parametrize("build", list(BUILDS))
def test_every_equipment_type_at_once_accelerations(build):
    """All six items on the 3D arm in one assembly: coupled accelerations and each wrench."""
    _assert_instantaneous(instantaneous_errors(assemble(spatial_arm(), every_equipment()), BUILDS[build], seed=2))


@pytest.mark.parametrize("build", list(BUILDS))
def test_four_link_accelerations(build):
    _assert_instantaneous(instantaneous_errors(planar_four_link(), BUILDS[build], seed=3))


# -- trajectories (the independent build) -----------------------------------------------------

@pytest.mark.parametrize("variant", ["vertical", "intermediate", "horizontal"])
def test_two_link_smd_trajectory(variant):
    case = get_case("two-link-smd", variant)
    assert_trajectories_agree(trajectory_errors(case.system, case.x0, t_end=3.0))


def test_four_link_two_items_trajectory():
    """Equipment on two links, joint damping and a constant actuator input, 3 s."""
    system = planar_four_link()
    x0 = system.initial_state([-0.6, 0.4, -0.3, 0.5])
    assert_trajectories_agree(trajectory_errors(system, x0, t_end=3.0, tau=[0.5, -0.2, 0.1, 0.05]))


def moving_start(system, seed):
    """Angles ±0.5 rad and rates ±0.5 rad/s, offsets ±2 cm and rates ±5 cm/s, uniform, seeded."""
    rng = np.random.default_rng(seed)
    rev = np.array([j.kind == "revolute" for j in system.model.coordinate_joints])
    q0 = np.where(rev, 0.5, 0.02) * rng.uniform(-1, 1, rev.size)
    v0 = np.where(rev, 0.5, 0.05) * rng.uniform(-1, 1, rev.size)
    return np.r_[q0, v0]


@pytest.mark.parametrize("item", list(EQUIPMENT))
def test_each_equipment_type_trajectory(item):
    """Each type alone on the 3D arm, from a moving start with the equipment displaced, 1 s."""
    system = assemble(spatial_arm(), [EQUIPMENT[item]])
    seed = 10 + list(EQUIPMENT).index(item)
    assert_trajectories_agree(trajectory_errors(system, moving_start(system, seed), t_end=1.0))


def test_every_equipment_type_at_once_trajectory():
    system = assemble(spatial_arm(), every_equipment())
    assert_trajectories_agree(trajectory_errors(system, moving_start(system, 20), t_end=1.0))


# -- the figures in docs/validation-mujoco.md: `PYTHONPATH=src python tests/validation/test_mujoco.py` --

def _trajectory_cases():
    for v in ("vertical", "intermediate", "horizontal"):
        case = get_case("two-link-smd", v)
        yield f"two-link-smd {v}", case.system, case.x0, 3.0, None
    system = planar_four_link()
    yield "four-link smd+pendulum", system, system.initial_state([-0.6, 0.4, -0.3, 0.5]), 3.0, [0.5, -0.2, 0.1, 0.05]
    for i, item in enumerate(EQUIPMENT):
        system = assemble(spatial_arm(), [EQUIPMENT[item]])
        yield f"3D arm + {item}", system, moving_start(system, 10 + i), 1.0, None
    system = assemble(spatial_arm(), every_equipment())
    yield "3D arm + all six", system, moving_start(system, 20), 1.0, None


def _worst(errors, units):
    return max((e for e, u in errors.values() if u in units), default=0.0)


def print_figures():
    print("| case | t_end | Δangle (rad) | Δlength (m) | Δrate (rad/s, m/s) | Δangle, Δlength vs rtol 1e-12 |")
    print("|---|---|---|---|---|---|")
    for name, system, x0, t_end, tau in _trajectory_cases():
        e = trajectory_errors(system, x0, t_end=t_end, tau=tau)
        f = trajectory_errors(system, x0, t_end=t_end, tau=tau, rtol=1e-12)
        print(f"| {name} | {t_end:g} s | {_worst(e, {'rad'}):.1e} | {_worst(e, {'m'}):.1e} | "
              f"{_worst(e, {'rad/s', 'm/s'}):.1e} | {_worst(f, {'rad'}):.1e}, {_worst(f, {'m'}):.1e} |")
    print("\n| model | build | acc | wrench | mass matrix | energy | site pose |")
    print("|---|---|---|---|---|---|---|")
    models = [("two-link-smd", get_case("two-link-smd").system),("four-link", planar_four_link()), ("3D arm + all six", assemble(spatial_arm(), every_equipment()))]
    for name, system in models:
        for b, build in BUILDS.items():
            e = instantaneous_errors(system, build, seed=1, count=20)
            print(f"| {name} | {b} | {e['acc']:.1e} | {e['wrench']:.1e} | {e['mass_matrix']:.1e} | "
                  f"{e['energy']:.1e} | {max(e['site_pos'], e['site_rot']):.1e} |")

    print("\n| case | MuJoCo step 1e-4 vs 5e-5: Δangle (rad), Δlength (m) |")
    print("|---|---|")
    for name, system, x0, t_end, tau in _trajectory_cases():
        runs = []
        for h in (MJ_STEP, MJ_STEP / 2):
            m, _ = independent_build(system, timestep=h)
            tau_full = None if tau is None else np.r_[tau, np.zeros(system.nq - system.primary.nq)]
            runs.append(simulate_mujoco(m, state_map(system.model, m), x0, t_end=t_end, dt=0.01, tau=tau_full))
        d = {c: (float(np.max(np.abs(runs[0][c] - runs[1][c]))), runs[0].units[c]) for c in runs[0].names}
        print(f"| {name} | {_worst(d, {'rad'}):.1e}, {_worst(d, {'m'}):.1e} |")
    print("\n| inertia floor | acc, four-link | acc, 3D arm + all six |")
    print("|---|---|---|")
    for floor in (1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10):
        def build(sysm):
            return load(sysm.model, timestep=MJ_STEP, min_inertia=floor), exported_build(sysm)[1]
        a = [instantaneous_errors(sysm, build, seed=1, count=20)["acc"]
             for sysm in (planar_four_link(), assemble(spatial_arm(), every_equipment()))]
        print(f"| {floor:.0e} | {a[0]:.1e} | {a[1]:.1e} |")



if __name__ == "__main__":
    print_figures()
