"""``human-stand``: a sagittal human holding an upright posture, a backpack on springs swaying after a push.

A 75 kg, 1.78 m male (de Leva, sagittal, feet welded) stands upright (every
joint angle 0) and holds it by a PD controller on every joint,
``tau = tau_g + Kp (0 − q) − Kd v``.  The feedforward ``tau_g`` is the kernel's
inverse dynamics at the upright pose with ``v = a = 0``, the backpack hanging
at its static sag, so the pose is an exact equilibrium: with no push nothing
moves.

Gains per joint from the joint-space inertia diagonal at the pose:
``kp_i = M_ii ωn²``, ``kd_i = 2 ζ ωn M_ii`` (``ωn = 2π · 1.5 Hz``, ``ζ = 0.8``).
The smallest ``kp`` (the ankle's ~9e3 N·m/rad) is an order of magnitude above
the gravitational toppling stiffness ``m g h`` (~9e2, body and pack), so the posture is stable
and stiff; the backpack's own frequency (2.6 Hz) sits above the posture's.

The backpack: 15 kg on a 2D spring (``k = 4000`` N/m per axis) at ``back``,
10 cm behind it.  ``c`` gives a damping ratio of 0.1,
``c = 2 · 0.1 · sqrt(k m)`` ≈ 49 N·s/m: about five visible oscillations whose
amplitude falls by e⁻¹ every 0.6 s.  The push is a forward velocity of
0.5 m/s of the backpack at t = 0 (an amplitude of ~3 cm).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.equipment.types import PointMassSpring
from equipoise.model.human import human
from equipoise.system.assembly import System, assemble
from equipoise.system.signals import InputSignal, PDController

HEIGHT_M, MASS_KG, SEX = 1.78, 75.0, "male"
BACKPACK = {"mass": 15.0, "k": 4000.0, "zeta": 0.1, "rest": (-0.10, 0.0, 0.0)}
POSTURE_HZ, POSTURE_ZETA = 1.5, 0.8
PUSH_MPS = 0.5
# the reference is one held pose; it spans far beyond any run of this case
HOLD_S = 1.0e4


def backpack_damping(mass: float, k: float, zeta: float) -> float:
    """``c = 2 ζ sqrt(k m)`` (N·s/m): the damper for damping ratio ``zeta``."""
    return 2.0 * zeta * math.sqrt(k * mass)


def _inverse_dynamics(system: System, q: np.ndarray) -> np.ndarray:
    qs = ca.SX.sym("q", system.nq)
    z = ca.SX.zeros(system.nq)
    f = ca.Function("id", [qs], [K.inverse_dynamics(system.model, qs, z, z)])
    return np.asarray(f(q), float).reshape(-1)


def _mass_matrix_diagonal(system: System, q: np.ndarray) -> np.ndarray:
    qs = ca.SX.sym("q", system.nq)
    f = ca.Function("M", [qs], [ca.diag(K.crba(system.model, qs))])
    return np.asarray(f(q), float).reshape(-1)


def human_stand(*, backpack: bool = True, push_mps: float = PUSH_MPS):
    """``(system, x0, controller)``: the standing human, with or without the backpack pushed at ``push_mps``."""
    body = human(height=HEIGHT_M, mass=MASS_KG, sex=SEX, plane="sagittal", base="feet", name="human-stand")
    items = []
    if backpack:
        b = BACKPACK
        items.append(PointMassSpring("backpack", "back", mass=b["mass"], k=b["k"],
                                     c=backpack_damping(b["mass"], b["k"], b["zeta"]), dims=2, rest=b["rest"]))
    system = assemble(body, items)
    npq = body.nq
    q = np.zeros(system.nq)
    v = np.zeros(system.nq)
    if backpack:
        s = system.equipment_slice("backpack")
        # at zero deflection the force holding the mass is gravity's alone; the spring carries it at -G/k
        q[s] = -_inverse_dynamics(system, q)[s] / items[0].k
        v[s.start] = push_mps
    tau_g = _inverse_dynamics(system, q)[:npq]
    m_diag = _mass_matrix_diagonal(system, q)[:npq]
    wn = 2.0 * math.pi * POSTURE_HZ
    names = system.coordinate_names[:npq]
    ref = InputSignal(np.array([0.0, HOLD_S]), np.zeros((2 * npq, 2)),
                      (*names, *(f"{c}_dot" for c in names)), "linear",
                      {"kind": "held upright posture", "q": "0"})
    ctrl = PDController(reference=ref, kp=(m_diag * wn ** 2).tolist(),
                        kd=(2.0 * POSTURE_ZETA * wn * m_diag).tolist(), feedforward=tau_g.tolist())
    return system, np.concatenate([q, v]), ctrl


def stance_numbers(traj, system: System) -> dict:
    """How well the posture held and how the backpack swayed: the numbers a human-stand report leads with."""
    body = system.coordinate_names[:system.primary.nq]
    dev = {j: float(np.abs(traj[j]).max()) for j in body}
    worst = max(dev, key=dev.get)
    out = {"max_joint_deviation_deg": math.degrees(dev[worst]), "at_joint": worst}
    if "backpack.x" in traj:
        t, half = traj.time, min(0.5, float(traj.time[-1]) / 2)
        x0, y0 = 0.0, traj["backpack.y"][0]  # from the static pose (x rest, y sagged)
        sway = np.hypot(traj["backpack.x"] - x0, traj["backpack.y"] - y0)
        F = np.sqrt(sum(traj[f"backpack.{c}"] ** 2 for c in ("Fx", "Fy", "Fz")))
        out.update({"backpack_sway_first_m": float(sway[t <= half].max()),
                    "backpack_sway_last_m": float(sway[t >= t[-1] - half].max()),
                    "window_s": half, "max_load_on_back_N": float(F.max())})
    return out


def stance_key_numbers(traj, system: System) -> tuple[str, dict, str]:
    """``("stance", numbers, one line)``: what a human-stand run's summary and console lead with."""
    st = stance_numbers(traj, system)
    line = f"posture: max joint deviation {st['max_joint_deviation_deg']:.2f}° ({st['at_joint']})"
    if "backpack_sway_first_m" in st:
        line += (f"; backpack sway {1e3 * st['backpack_sway_first_m']:.1f} mm in the first {st['window_s']:g} s, "
                 f"{1e3 * st['backpack_sway_last_m']:.2f} mm in the last; max load on back "
                 f"{st['max_load_on_back_N']:.0f} N")
    return "stance", st, line
