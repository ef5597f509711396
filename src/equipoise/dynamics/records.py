"""The two records that cross a subsystem boundary.

* :class:`AttachmentKinematics` goes from the body to the equipment: the pose,
  velocity and acceleration of the attachment site, all in world axes.
* :class:`Wrench` goes back: the force and moment that the equipment exerts
  *on the body*, in world axes, the moment taken about the attachment point.

Both hold CasADi symbols or NumPy arrays alike, and flatten to fixed-size
vectors (:data:`KIN_SIZE`, :data:`WRENCH_SIZE`) so that they can pass through
``casadi.Function`` boundaries and co-simulation buffers.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

KIN_SIZE = 24
WRENCH_SIZE = 6


def _cat(parts):
    if any(isinstance(x, (ca.SX, ca.MX)) for x in parts):
        return ca.vertcat(*parts)
    return np.concatenate([np.asarray(x, float).reshape(-1) for x in parts])


@dataclass(frozen=True, eq=False)
class AttachmentKinematics:
    """Kinematics of site S in world W.

    ``p_WS`` position (m), ``R_WS`` orientation, ``v_WS`` velocity of the site
    point (m/s), ``w_WS`` angular velocity (rad/s), ``a_WS`` acceleration of the
    site point (m/s²), ``alpha_WS`` angular acceleration (rad/s²).
    """

    p_WS: object
    R_WS: object
    v_WS: object
    w_WS: object
    a_WS: object
    alpha_WS: object

    def to_vector(self):
        """Flat 24-vector: p, R (column-major), v, w, a, alpha."""
        R = self.R_WS
        Rv = ca.reshape(R, 9, 1) if isinstance(R, (ca.SX, ca.MX, ca.DM)) else np.asarray(R).reshape(-1, order="F")
        return _cat([self.p_WS, Rv, self.v_WS, self.w_WS, self.a_WS, self.alpha_WS])

    @classmethod
    def from_vector(cls, x) -> "AttachmentKinematics":
        if isinstance(x, (ca.SX, ca.MX, ca.DM)):
            R = ca.reshape(x[3:12], 3, 3)
        else:
            x = np.asarray(x, float).reshape(-1)
            R = x[3:12].reshape(3, 3, order="F")
        return cls(x[0:3], R, x[12:15], x[15:18], x[18:21], x[21:24])

    @classmethod
    def at_rest(cls, p_WS=(0.0, 0.0, 0.0), R_WS=None) -> "AttachmentKinematics":
        z = np.zeros(3)
        return cls(np.asarray(p_WS, float), np.eye(3) if R_WS is None else np.asarray(R_WS, float), z, z, z, z)


@dataclass(frozen=True, eq=False)
class Wrench:
    """Force ``f_W`` (N) and moment ``n_W`` (N·m, about the site point) on the body, world axes."""

    f_W: object
    n_W: object

    def to_vector(self):
        """Flat 6-vector ``[f; n]`` (the CSV order Fx, Fy, Fz, Mx, My, Mz)."""
        return _cat([self.f_W, self.n_W])

    @classmethod
    def from_vector(cls, x) -> "Wrench":
        if not isinstance(x, (ca.SX, ca.MX, ca.DM)):
            x = np.asarray(x, float).reshape(-1)
        return cls(x[0:3], x[3:6])

    @classmethod
    def zero(cls) -> "Wrench":
        return cls(np.zeros(3), np.zeros(3))
