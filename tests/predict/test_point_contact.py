"""Contact forces as decision variables: Q = Jᵀ F on a floating base, checked against the foot-fixed body."""

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.human_tasks import box_lift_problem, lift_system

POSE = {"ankle": 0.15, "knee": 0.6, "hip": 0.9, "lumbar": 0.3, "shoulder": 0.5, "elbow": 0.4}


def _static_split(floating, q):
    """Joint torques and contact forces holding the floating body still at ``q`` (least squares, exact here)."""
    c = floating.contacts
    model = floating.system.model
    n, m = model.nq, floating.system.primary.nq
    G = np.asarray(K.inverse_dynamics(model, ca.DM(q), ca.DM.zeros(n), ca.DM.zeros(n))).ravel()
    # Q(F) is linear in F: its columns by unit forces
    cols = [np.asarray(c.generalized_forces(model, ca.DM(q), ca.DM(np.eye(c.n_forces)[j]))).ravel()
            for j in range(c.n_forces)]
    Qm = np.array(cols).T
    free = [floating.coordinates.index(u) for u in c.unactuated]
    F, *_ = np.linalg.lstsq(Qm[free], -G[free], rcond=None)
    return G + Qm @ F, F


def test_floating_body_on_heel_and_toe_holds_like_the_welded_foot():
    """Standing still in a crouch: the floating base needs no actuator, the joint torques are the foot-fixed
    body's, the contact forces carry the weight, and their centre of pressure is the base force's (1e-9)."""
    feet = box_lift_problem(lift_system(equipment="none"))
    floating = box_lift_problem(lift_system(equipment="none", base="floating"))
    # the same crouch in both coordinate sets: the pelvis pose from the foot-fixed body's kinematics
    body_f, body_l = feet.system.primary, floating.system.primary
    qf = np.array([POSE.get(c, 0.0) for c in body_f.coordinate_names])
    fk = K.forward_kinematics(body_f, ca.DM(qf))
    i = body_f.body_index("pelvis")
    R, p = np.asarray(ca.DM(fk.R_WB[i])), np.asarray(ca.DM(fk.p_WB[i])).ravel()
    p0 = np.asarray(ca.DM(K.forward_kinematics(body_f, ca.DM.zeros(body_f.nq)).p_WB[i])).ravel()
    pelvis = {"pelvis_tx": p[0] - p0[0], "pelvis_ty": p[1] - p0[1], "pelvis_tilt": np.arctan2(R[1, 0], R[0, 0])}
    ql = np.array([pelvis.get(c, POSE.get(c, 0.0)) for c in body_l.coordinate_names])
    for s in ("heel", "toe"):  # the feet are where the welded foot is
        a = np.asarray(ca.DM(K.site_kinematics(body_f, s, ca.DM(qf)).p_WS)).ravel()
        b = np.asarray(ca.DM(K.site_kinematics(body_l, s, ca.DM(ql)).p_WS)).ravel()
        assert np.allclose(a, b, atol=1e-12)
    tau_l, F = _static_split(floating, ql)
    z = ca.DM.zeros(feet.system.nq)
    tau_f, f_base = K.rnea(feet.system.model, ca.DM(qf), z, z, return_base_force=True)
    tau_f, f_base = np.asarray(tau_f).ravel(), np.asarray(f_base).ravel()
    scale = np.max(np.abs(tau_f))
    for c in floating.contacts.unactuated:
        assert abs(tau_l[body_l.coordinate_names.index(c)]) <= 1e-9 * scale
    for j, c in enumerate(body_f.coordinate_names):
        assert abs(tau_l[body_l.coordinate_names.index(c)] - tau_f[j]) <= 1e-9 * scale
    Fy = F[1] + F[3]
    assert abs(Fy - f_base[4]) <= 1e-9 * f_base[4] and abs(F[0] + F[2] - f_base[3]) <= 1e-9 * f_base[4]
    x = floating.contacts.points_W(body_l)[:, 0]
    assert abs((x[0] * F[1] + x[1] * F[3]) / Fy - f_base[2] / f_base[4]) <= 1e-9


def test_formulation_carries_the_forces_and_frees_no_actuator_on_the_base():
    pr = box_lift_problem(lift_system(equipment="none", base="floating"))
    form = Formulation(pr, HermiteSimpson(3), Simultaneous())
    m, nf = pr.system.primary.nq, pr.contacts.n_forces
    assert form.sizes.n_torques == m + nf
    lo, hi = form.bounds_x
    base = form.grid.iz(1, 3 * m)  # node 1's torque block
    for c in pr.contacts.unactuated:
        j = pr.coordinates.index(c)
        assert lo[base + j] == hi[base + j] == 0.0
    assert list(lo[base + m:base + m + nf]) == [-np.inf, 0.0, -np.inf, 0.0]  # F_y >= 0: the ground only pushes
    # at a still crouch with the static split, the pointwise dynamics rows vanish
    q = np.zeros(m)
    q[[pr.coordinates.index(c) for c in ("knee", "hip")]] = 0.3, 0.3
    q[pr.coordinates.index("pelvis_ty")] = -0.01  # any pose: the stance rows are not checked here
    tau, F = _static_split(pr, q)
    y = np.r_[q, np.zeros(2 * m), tau, F]
    r = np.asarray(form.point(y, form.parameters()[: form.n_param]).__getitem__(0)).ravel()
    assert np.max(np.abs(r[:m])) <= 1e-9 * np.max(np.abs(tau))
