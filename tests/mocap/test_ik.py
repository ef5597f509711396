"""Marker-based inverse kinematics against motions known in advance.

The two-link arm's markers come from its closed-form forward kinematics (independent of the kernel);
the sagittal human's from the kernel, with markers added as sites.  Noise-free markers give the
motion back to 1e-8 rad; with noise of σ the error matches the least-squares prediction
σ·sqrt(diag((JᵀJ)⁻¹)), and the frames agree with scipy's least_squares from a cold start.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import least_squares

from equipoise.cases import get_case
from equipoise.errors import InputError
from equipoise.model.description import Site
from equipoise.model.human import builtin_human
from equipoise.prediction.ik import inverse_kinematics
from equipoise.results.markers import MarkerData, read_c3d, read_trc, write_c3d, write_trc

L1, L2 = 1.2, 0.9


def arm_motion(n=150, rate=100.0):
    t = np.arange(n) / rate
    q = np.column_stack([-0.8 + 0.9 * np.sin(2.0 * t), 0.4 + 1.1 * np.sin(3.1 * t + 0.5)])
    e1 = np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0]), 0 * t])
    e12 = np.column_stack([np.cos(q[:, 0] + q[:, 1]), np.sin(q[:, 0] + q[:, 1]), 0 * t])
    pos = np.stack([L1 * e1, L1 * e1 + L2 * e12], axis=1)
    return t, q, MarkerData(t, ("tip1", "tip2"), pos, rate)


def human_with_markers():
    m = builtin_human("human-male-sagittal")
    extra = (Site("knee_lat", "shank", [0.03, 0.2, 0.05]), Site("thigh_front", "thigh", [0.05, 0.2, 0.0]),
             Site("elbow_lat", "upper_arm", [0.0, -0.25, 0.03]), Site("forearm", "forearm", [0.02, -0.15, 0.0]),
             Site("knuckle", "hand", [0.03, -0.05, 0.0]))
    return replace(m, sites=m.sites + extra)


def kernel_markers(model):
    """``(names, f)``: ``f(q)`` (N x nq) gives every site's position, N x M x 3, from the kernel."""
    import casadi as ca

    from equipoise.dynamics.kinematics import forward_kinematics, sites_kinematics

    names = [s.name for s in model.sites]
    qs = ca.SX.sym("q", model.nq)
    f = ca.Function("p", [qs], [ca.horzcat(*[k.p_WS for k in sites_kinematics(model, forward_kinematics(model, qs), names)])])
    return names, lambda q: np.array(f.map(q.shape[0])(q.T)).reshape(3, len(names), -1, order="F").transpose(2, 1, 0)


def test_arm_noise_free_is_exact_and_residual_zero():
    t, q, mk = arm_motion()
    r = inverse_kinematics(get_case("two-link-smd", None).system.primary, mk, q0=[-0.7, 0.5])
    assert r.ok and r.coordinates == ("theta1", "theta2") and r.markers == ("tip1", "tip2")
    assert np.abs(r.q - q).max() < 1e-8
    assert max(r.max.values()) < 1e-12 and r.rank == 2 and not r.undetermined


def test_arm_from_trc_and_c3d_files(tmp_path, request):
    t, q, mk = arm_motion()
    arm = get_case("two-link-smd", None).system.primary
    r = inverse_kinematics(arm, read_trc(write_trc(mk, tmp_path / "arm.trc", units="mm")), q0=[-0.7, 0.5])
    assert np.abs(r.q - q).max() < 1e-8
    request.getfixturevalue("ezc3d")
    r = inverse_kinematics(arm, read_c3d(write_c3d(mk, tmp_path / "arm.c3d")), q0=[-0.7, 0.5])
    # C3D's 32-bit floats: 2e-3 m * 2^-24 per coordinate -> below 1e-6 rad
    assert r.ok and np.abs(r.q - q).max() < 1e-6


def test_human_noise_free_exact_then_noisy_to_the_noise_level_with_a_marker_dropped():
    model = human_with_markers()
    n, rate = 120, 100.0
    t = np.arange(n) / rate
    q = np.column_stack([0.3 * np.sin(2 * np.pi * (0.5 + 0.1 * i) * t + i) for i in range(model.nq)])
    names, sites_at = kernel_markers(model)
    pos = sites_at(q)
    r = inverse_kinematics(model, MarkerData(t, tuple(names), pos, rate))
    assert r.ok and np.abs(r.q - q).max() < 1e-8 and r.rank == model.nq

    sigma = 1e-3  # 1 mm, each axis
    rng = np.random.default_rng(7)
    noisy = pos + rng.normal(0.0, sigma, pos.shape)
    drop = names.index("elbow_lat")
    noisy[40:70, drop] = np.nan
    rn = inverse_kinematics(model, MarkerData(t, tuple(names), noisy, rate))
    assert rn.ok and np.isnan(rn.residual[40:70, drop]).all() and np.isfinite(rn.residual[:40]).all()
    # the least-squares prediction of the error, from the Jacobian at the true motion (planar: x and y only)
    from equipoise.prediction.ik import _functions

    *_, jac = _functions(model, tuple(names))
    seen = np.isfinite(noisy).all(axis=2)
    pred = np.zeros_like(q)
    for k in range(n):
        J = np.array(jac(q[k], np.zeros(3 * len(names)), seen[k] * 1.0))
        pred[k] = sigma * np.sqrt(np.diag(np.linalg.pinv(J.T @ J)))
    err_rms, pred_rms = np.sqrt(np.mean((rn.q - q) ** 2, axis=0)), np.sqrt(np.mean(pred**2, axis=0))
    assert np.all(err_rms < 1.5 * pred_rms) and np.all(err_rms > 0.5 * pred_rms), (err_rms, pred_rms)
    # marker residuals: the sum of squares is σ² times the degrees of freedom left, 3·(markers seen) − nq
    ratio = np.nansum(rn.residual**2) / (sigma**2 * np.sum(3 * seen.sum(axis=1) - model.nq))
    assert 0.9 < ratio < 1.1, ratio
    # each frame is the least-squares optimum: scipy from a cold start agrees
    for k in (0, 55, 119):
        w = seen[k]

        def res(qk):
            return (sites_at(qk[None, :])[0] - noisy[k])[w].reshape(-1)
        ref = least_squares(res, np.zeros(model.nq), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.abs(ref.x - rn.q[k]).max() < 1e-6


def test_unobserved_coordinates_and_unused_markers():
    t, q, mk = arm_motion(n=20)
    system = get_case("two-link-smd", None).system  # the assembled tree: smd.r has no marker
    extra = MarkerData(mk.time, mk.names + ("lab_origin",), np.concatenate([mk.positions, np.zeros((20, 1, 3))], 1), mk.rate)
    r = inverse_kinematics(system.model, extra, q0=[-0.7, 0.5, 0.0])
    assert r.undetermined == ("smd.r",) and r.unused == ("lab_origin",) and r.rank == 2
    assert np.abs(r.q[:, :2] - q).max() < 1e-8 and np.all(r.q[:, 2] == 0.0)


def test_bad_inputs_are_one_clear_error():
    t, q, mk = arm_motion(n=5)
    arm = get_case("two-link-smd", None).system.primary
    other = MarkerData(mk.time, ("a", "b"), mk.positions, mk.rate)
    with pytest.raises(InputError, match="none of the markers"):
        inverse_kinematics(arm, other)
    with pytest.raises(InputError, match="no sites"):
        inverse_kinematics(arm, other, sites={"a": "elbow"})
    with pytest.raises(InputError, match="weight"):
        inverse_kinematics(arm, mk, weights={"tip1": -1})
    with pytest.raises(InputError, match="tol must be a positive"):
        inverse_kinematics(arm, mk, tol=0.0)
    with pytest.raises(InputError, match="q0"):
        inverse_kinematics(arm, mk, q0=[0.0])
    r = inverse_kinematics(arm, other, sites={"a": "tip1", "b": "tip2"}, q0=[-0.7, 0.5])
    assert np.abs(r.q - q).max() < 1e-8 and r.sites == ("tip1", "tip2")
