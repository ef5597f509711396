"""The de Leva builder against values computed by hand from Table 4 of de Leva (1996).

Every expected number below is typed from the paper's table (male | female):
length (mm) of the reference subject, mass %, CM % from the row's origin, and
radii of gyration % (sagittal, transverse, longitudinal); reference statures
1741 | 1735 mm.  Tolerances are round-off (1e-12 relative).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from equipoise.dynamics import kernel as K
from equipoise.model import deleva
from equipoise.model.human import BUILTIN_HUMANS, anthropometry, builtin_human, human

REF = {"male": 1.741, "female": 1.735}
FEMALE_SUM = 0.9999  # the printed female mass fractions sum to 99.99 %
# (length mm, mass %, CM % from origin, r_sag, r_trans, r_long) typed from Table 4
THIGH = {"male": (422.2, 14.16, 40.95, 32.9, 32.9, 14.9), "female": (368.5, 14.78, 36.12, 36.9, 36.4, 16.2)}
UPPER_ARM = {"male": (281.7, 2.71, 57.72, 28.5, 26.9, 15.8), "female": (275.1, 2.55, 57.54, 27.8, 26.0, 14.8)}
FOREARM = {"male": (268.9, 1.62, 45.74, 27.6, 26.5, 12.1), "female": (264.3, 1.38, 45.59, 26.1, 25.7, 9.4)}
SHANK_AJC = {"male": (440.3, 4.33, 43.95, 25.1, 24.6, 10.2), "female": (438.6, 4.81, 43.52, 26.7, 26.3, 9.2)}
HEAD_CERV = {"male": (242.9, 6.94, 50.02, 30.3, 31.5, 26.1), "female": (243.7, 6.68, 48.41, 27.1, 29.5, 26.1)}
UPT = {"male": (170.7, 15.96, 29.99, 71.6, 45.4, 65.9), "female": (142.5, 15.45, 20.77, 74.6, 50.2, 71.8)}
MPT = {"male": (215.5, 16.33, 45.02, 48.2, 38.3, 46.8), "female": (205.3, 14.65, 45.12, 43.3, 35.4, 41.5)}
LPT = {"male": (145.7, 11.17, 61.15, 61.5, 55.1, 58.7), "female": (181.5, 12.47, 49.20, 43.3, 40.2, 44.4)}
TRUNK_L = {"male": 531.9, "female": 529.3}
FOOT = {"male": (258.1, 1.37, 44.15, 25.7, 24.5, 12.4), "female": (228.3, 1.29, 40.14, 29.9, 27.9, 13.9)}

SUBJECTS = [(1.62, 55.0, "female"), (1.95, 98.0, "female"), (1.62, 55.0, "male"), (1.95, 98.0, "male")]
REL = 1e-12


def _frac(sex):
    return 1.0 if sex == "male" else 1.0 / FEMALE_SUM


def _body(model, name):
    return model.bodies[model.body_index(name)].inertial


def _site_W(model, site, q=None):
    q = np.zeros(model.nq) if q is None else q
    kin = K.site_kinematics(model, site, ca.DM(q))
    return np.asarray(kin.p_WS, float).reshape(3)


@pytest.mark.parametrize("height,mass,sex", SUBJECTS)
def test_segment_parameters_by_hand(height, mass, sex):
    s = height / REF[sex] / 1000.0  # mm of the reference subject -> m of this one
    m3 = human(height=height, mass=mass, sex=sex, plane="3d", base="pelvis")
    m2 = human(height=height, mass=mass, sex=sex)
    for name, row, down in (("thigh", THIGH, True), ("upper_arm", UPPER_ARM, True), ("forearm", FOREARM, True),
                            ("shank", SHANK_AJC, True)):
        L, mp, cm, rs, rt, rl = row[sex]
        m_seg = mp / 100 * mass * _frac(sex)
        Ls = L * s
        b = _body(m3, name + "_r")
        assert b.mass == pytest.approx(m_seg, rel=REL)
        # centre of mass below the proximal joint (the origin of the row) by CM % of the length
        np.testing.assert_allclose(b.com, [0, -cm / 100 * Ls, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.diag(b.I_c), m_seg * (np.array([rs, rl, rt]) / 100 * Ls) ** 2, rtol=REL)
        # the sagittal model lumps both sides: twice the mass and inertia, same centre of mass
        b2 = _body(m2, name)
        assert b2.mass == pytest.approx(2 * m_seg, rel=REL)
        assert b2.I_c[2, 2] == pytest.approx(2 * m_seg * (rt / 100 * Ls) ** 2, rel=REL)
    # foot: long axis forward, centre of mass CM % from the heel
    L, mp, cm, rs, rt, rl = FOOT[sex]
    foot = _body(m3, "foot_r")
    m_foot = mp / 100 * mass * _frac(sex)
    np.testing.assert_allclose(np.diag(foot.I_c), m_foot * (np.array([rl, rs, rt]) / 100 * L * s) ** 2, rtol=REL)
    p_heel = _site_W(m3, "heel_r")
    p_toe = _site_W(m3, "toe_r")
    assert np.linalg.norm(p_toe - p_heel) == pytest.approx(L * s, rel=REL)
    # head and neck VERT-CERV, COM CM % below the vertex
    L, mp, cm, *_ = HEAD_CERV[sex]
    head = _body(m3, "head")
    assert head.mass == pytest.approx(mp / 100 * mass * _frac(sex), rel=REL)
    # the head frame is at the neck joint; head_top (VERT) is the row's origin
    assert m3.site("head_top").p_BS[1] == pytest.approx(L * s, rel=REL)
    assert m3.site("head_top").p_BS[1] - head.com[1] == pytest.approx(cm / 100 * L * s, rel=REL)


@pytest.mark.parametrize("height,mass,sex", SUBJECTS)
def test_torso_combines_upper_and_middle_trunk(height, mass, sex):
    s = height / REF[sex] / 1000.0
    (Lu, mu, cu, rsu, rtu, rlu), (Lm, mm, cmm, rsm, rtm, rlm) = UPT[sex], MPT[sex]
    f = mass * _frac(sex) / 100
    Mu, Mm = mu * f, mm * f
    # positions below SUPR (the neck joint), parallel axes about the joint centre of mass
    du, dm = cu / 100 * Lu * s, (Lu + cmm / 100 * Lm) * s
    c = (Mu * du + Mm * dm) / (Mu + Mm)
    Izz = Mu * (rtu / 100 * Lu * s) ** 2 + Mm * (rtm / 100 * Lm * s) ** 2 + Mu * (du - c) ** 2 + Mm * (dm - c) ** 2
    Iyy = Mu * (rlu / 100 * Lu * s) ** 2 + Mm * (rlm / 100 * Lm * s) ** 2
    model = human(height=height, mass=mass, sex=sex, plane="3d", base="pelvis")
    torso = _body(model, "torso")
    assert torso.mass == pytest.approx(Mu + Mm, rel=REL)
    # the torso frame sits at the lumbar joint (OMPH), (Lm + Lu) below SUPR
    assert torso.com[1] == pytest.approx((Lu + Lm) * s - c, rel=REL)
    assert torso.I_c[2, 2] == pytest.approx(Izz, rel=REL)
    assert torso.I_c[1, 1] == pytest.approx(Iyy, rel=REL)
    L, mp, cm, *_ = LPT[sex]
    pelvis = _body(model, "pelvis")
    assert pelvis.mass == pytest.approx(mp * f, rel=REL)
    # the pelvis frame sits at the hips (MIDH); its CM is CM % of the length below OMPH
    assert pelvis.com[1] == pytest.approx((1 - cm / 100) * L * s, rel=REL)


@pytest.mark.parametrize("height,mass,sex", SUBJECTS)
@pytest.mark.parametrize("plane,base", [("sagittal", "feet"), ("sagittal", "floating"), ("3d", "pelvis"),
                                        ("3d", "floating")])
def test_total_mass_exact_and_stature(height, mass, sex, plane, base):
    model = human(height=height, mass=mass, sex=sex, plane=plane, base=base)
    assert model.total_mass() == pytest.approx(mass, rel=1e-15, abs=0)
    assert _site_W(model, "head_top")[1] == pytest.approx(height, rel=1e-14)
    heel = "heel" if plane == "sagittal" else "heel_l"
    assert _site_W(model, heel)[1] == pytest.approx(0.0, abs=1e-14)
    # the ankle closes the chain: height minus shank, thigh, trunk and head lengths
    s = height / REF[sex] / 1000.0
    y_ankle = height - (SHANK_AJC[sex][0] + THIGH[sex][0] + TRUNK_L[sex] + HEAD_CERV[sex][0]) * s
    anth = anthropometry(height=height, mass=mass, sex=sex, plane=plane)
    ankle = next(j for j in anth.joints if j.name in ("ankle", "ankle_r"))
    assert ankle.p_W[1] == pytest.approx(y_ankle, rel=1e-12)


def test_table_masses_sum():
    assert deleva.printed_mass_sum("male") == pytest.approx(1.0, abs=1e-12)
    assert deleva.printed_mass_sum("female") == pytest.approx(FEMALE_SUM, abs=1e-12)
    rows = deleva.table("male")
    # the three trunk rows partition the trunk in mass and length
    for sex in ("male", "female"):
        rows = deleva.table(sex)
        parts = ("upper_trunk", "mid_trunk", "lower_trunk")
        assert sum(rows[p].mass for p in parts) == pytest.approx(rows["trunk"].mass, abs=1e-12)
        assert sum(rows[p].length for p in parts) == pytest.approx(rows["trunk"].length, abs=1e-12)


def test_whole_body_centre_of_mass_is_plausible():
    # standing adults: centre of mass at about 55-57 % of stature
    for sex in ("male", "female"):
        model = human(height=1.75, mass=70.0, sex=sex, plane="3d")
        V = float(K.potential_energy(model, ca.DM.zeros(model.nq)))
        c_y = V / (70.0 * 9.81)
        assert 0.53 < c_y / 1.75 < 0.60, (sex, c_y / 1.75)


def test_sites_documented_and_mirrored():
    sag = human(height=1.8, mass=80.0, sex="male")
    assert {s.name for s in sag.sites} == {"head_top", "back", "chest", "pelvis_belt", "hand", "heel", "toe"}
    m3 = human(height=1.8, mass=80.0, sex="male", plane="3d")
    names = {s.name for s in m3.sites}
    assert names == {"head_top", "back", "chest", "pelvis_belt", "hand_l", "hand_r", "heel_l", "heel_r",
                     "toe_l", "toe_r"}
    for a in ("hand", "heel", "toe"):
        pr, pl = _site_W(m3, a + "_r"), _site_W(m3, a + "_l")
        np.testing.assert_allclose(pr * [1, 1, -1], pl, atol=1e-14)
        assert pr[2] > 0  # z points to the subject's right
    back, chest = _site_W(m3, "back"), _site_W(m3, "chest")
    assert back[0] < 0 < chest[0]


def test_signs_mean_the_same_motion():
    sag = human(height=1.8, mass=80.0, sex="male")
    q = dict.fromkeys(sag.coordinate_names, 0.0)

    def head_x(**kw):
        qq = np.array([kw.get(c, 0.0) for c in sag.coordinate_names])
        return _site_W(sag, "head_top", qq)[0]

    assert head_x(ankle=0.1) > 0  # dorsiflexion with the foot on the ground: lean forward
    assert head_x(hip=0.1) > 0  # hip flexion with the legs fixed: trunk bends forward
    assert head_x(lumbar=0.1) > 0
    assert head_x(knee=0.1) < 0  # knee flexion over a fixed shank: the hips move back
    assert len(q) == 8
    m3 = human(height=1.8, mass=80.0, sex="male", plane="3d")
    names = m3.coordinate_names

    def site(s, **kw):
        return _site_W(m3, s, np.array([kw.get(c, 0.0) for c in names]))

    z0r, z0l = site("heel_r")[2], site("heel_l")[2]
    assert site("heel_r", hip_adduction_r=0.1)[2] < z0r  # towards the midline
    assert site("heel_l", hip_adduction_l=0.1)[2] > z0l
    assert site("toe_r", hip_flexion_r=0.3)[0] > site("toe_r")[0]
    assert site("toe_r", hip_rotation_r=0.3)[2] < site("toe_r")[2]  # internal rotation: toes in
    assert site("toe_l", hip_rotation_l=0.3)[2] > site("toe_l")[2]
    assert site("hand_r", shoulder_flexion_r=0.5)[0] > 0
    assert site("hand_r", elbow_r=0.5)[0] > 0


def test_floating_base_convention_and_singularity():
    fixed = human(height=1.8, mass=80.0, sex="male", plane="3d", base="pelvis")
    free = human(height=1.8, mass=80.0, sex="male", plane="3d", base="floating")
    assert free.coordinate_names[:6] == ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list",
                                         "pelvis_rotation")
    assert free.total_mass() == pytest.approx(80.0, rel=1e-15)
    for s in ("head_top", "hand_l", "toe_r", "back"):
        np.testing.assert_allclose(_site_W(free, s), _site_W(fixed, s), atol=1e-14)
    q = np.zeros(free.nq)
    q[:6] = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6]
    t, l, r = q[3:6]

    def R(axis, a):
        c, s_ = np.cos(a), np.sin(a)
        if axis == "x":
            return np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]])
        if axis == "y":
            return np.array([[c, 0, s_], [0, 1, 0], [-s_, 0, c]])
        return np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])

    R_WP = R("z", t) @ R("x", l) @ R("y", r)
    p_hip = np.array([0, fixed.joints[0].p_PJ[1], 0])
    expect = p_hip + q[:3] + R_WP @ (_site_W(fixed, "head_top") - p_hip)
    np.testing.assert_allclose(_site_W(free, "head_top", q), expect, atol=1e-13)
    # at list = 90 degrees the tilt and rotation axes align: the angular Jacobian loses rank
    q = np.zeros(free.nq)
    q[4] = np.pi / 2
    J = np.asarray(ca.evalf(K.site_jacobian(free, "head_top", ca.DM(q))), float)[:3, 3:6]
    assert np.linalg.matrix_rank(J, tol=1e-9) == 2
    q[4] = 0.3
    J = np.asarray(ca.evalf(K.site_jacobian(free, "head_top", ca.DM(q))), float)[:3, 3:6]
    assert np.linalg.matrix_rank(J, tol=1e-9) == 3


def test_builtins_and_errors():
    for name in BUILTIN_HUMANS:
        assert builtin_human(name).total_mass() == pytest.approx(BUILTIN_HUMANS[name]["mass"], rel=1e-15)
    with pytest.raises(ValueError, match="loop"):
        human(height=1.8, mass=80.0, sex="male", plane="3d", base="feet")
    with pytest.raises(ValueError, match="sex"):
        human(height=1.8, mass=80.0, sex="x")
    with pytest.raises(ValueError, match="height"):
        human(height=180.0, mass=80.0, sex="male")
    with pytest.raises(ValueError, match="mass"):
        human(height=1.8, mass=0.08, sex="male")
    with pytest.raises(KeyError):
        builtin_human("robot")


def test_against_pinocchio():
    pin = pytest.importorskip("pinocchio")
    from equipoise.export.pinocchio import to_pinocchio

    model = human(height=1.7, mass=65.0, sex="female", plane="3d", base="floating")
    ex = to_pinocchio(model)
    data = ex.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v, tau = rng.normal(size=(3, model.nv))
        M = np.asarray(K.crba(model, ca.DM(q)), float)
        Mp = pin.crba(ex.model, data, ex.q_to_pin(q))
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(M, Mp[np.ix_(ex.v_index, ex.v_index)], rtol=0, atol=1e-10 * np.abs(Mp).max())
        a = np.asarray(K.forward_dynamics(model, ca.DM(q), ca.DM(v), ca.DM(tau)), float).reshape(-1)
        ap = pin.aba(ex.model, data, ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(tau))
        np.testing.assert_allclose(a, ex.v_from_pin(ap), rtol=0, atol=1e-9 * max(1, np.abs(ap).max()))
