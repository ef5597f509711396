"""Spatial (6D) vector algebra on CasADi symbols, after Featherstone (2008).

Motion vectors are ``[omega; v]`` and force vectors ``[n; f]``, both 6×1,
angular part first.  A frame-to-frame transform is stored as the pose
``(R, p)`` of the child frame C in the parent frame P (``R = R_PC``,
``p = p_PC``) instead of a 6×6 matrix, as Pinocchio's ``SE3`` is: motions,
forces and inertias are carried across it by :func:`motion_to_child`,
:func:`force_to_parent` and :func:`inertia_to_parent`, which keeps the
symbolic graphs small.  Every function works on ``casadi.SX``/``MX``/``DM``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def skew(w):
    """The 3×3 cross-product matrix ``[w]×``."""
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def rodrigues(axis: np.ndarray, angle):
    """Rotation matrix for ``angle`` about the unit ``axis`` (constant)."""
    K = skew(ca.DM(axis))
    return ca.DM.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * ca.mtimes(K, K)


def ang(x):
    return x[0:3]


def lin(x):
    return x[3:6]


def motion_to_child(R, p, m):
    """Express motion vector ``m`` (parent coordinates) in child coordinates: ``X_CP m``."""
    w, v = ang(m), lin(m)
    Rt = R.T
    return ca.vertcat(ca.mtimes(Rt, w), ca.mtimes(Rt, v - ca.cross(p, w)))


def force_to_parent(R, p, f):
    """Express force vector ``f`` (child coordinates) in parent coordinates: ``X_CPᵀ f``."""
    fl = ca.mtimes(R, lin(f))
    return ca.vertcat(ca.mtimes(R, ang(f)) + ca.cross(p, fl), fl)


def inertia_to_parent(R, p, I):
    """Express spatial inertia ``I`` (child coordinates) in parent coordinates: ``X_CPᵀ I X_CP``.

    Blockwise, as Featherstone (2008) transforms inertias: rotate the three
    3×3 blocks into parent axes, then shift them by ``p``.  ``I`` is
    symmetric, so the lower-left block is the transpose of the upper-right.
    """
    A = ca.mtimes([R, I[0:3, 0:3], R.T])
    B = ca.mtimes([R, I[0:3, 3:6], R.T])
    C = ca.mtimes([R, I[3:6, 3:6], R.T])
    P = skew(p)
    upper_right = B + ca.mtimes(P, C)
    upper_left = A + ca.mtimes(P, B.T) - ca.mtimes(upper_right, P)
    return ca.vertcat(ca.horzcat(upper_left, upper_right), ca.horzcat(upper_right.T, C))


def cross_motion(v, m):
    """``v ×  m`` (spatial motion cross product)."""
    w, vl = ang(v), lin(v)
    return ca.vertcat(ca.cross(w, ang(m)), ca.cross(w, lin(m)) + ca.cross(vl, ang(m)))


def cross_force(v, f):
    """``v ×* f`` (spatial force cross product)."""
    w, vl = ang(v), lin(v)
    return ca.vertcat(ca.cross(w, ang(f)) + ca.cross(vl, lin(f)), ca.cross(w, lin(f)))


def spatial_inertia(mass: float, com: np.ndarray, I_c: np.ndarray) -> np.ndarray:
    """6×6 spatial inertia about the body-frame origin (numeric)."""
    c = np.asarray(com, float)
    C = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    top = np.hstack([I_c + mass * C @ C.T, mass * C])
    bot = np.hstack([mass * C.T, mass * np.eye(3)])
    return np.vstack([top, bot])


def compose(R_AB, p_AB, R_BC, p_BC):
    """Pose of C in A from the poses of B in A and C in B."""
    return ca.mtimes(R_AB, R_BC), p_AB + ca.mtimes(R_AB, p_BC)
