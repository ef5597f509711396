"""Body and equipment as separate subsystems, as ``casadi.Function``s.

The two subsystems talk only through the flat records of
:mod:`equipoise.dynamics.records`: attachment kinematics (24 per site) from the body,
wrenches (6 per item) back.  Both are built from the same definitions as the
monolithic assembly (the primary :class:`~equipoise.model.Model` and each
item's :class:`~equipoise.equipment.Equipment`), so nothing is written twice.

:class:`PrimarySubsystem` (``x_p = [q; v]`` of the body, ``E`` items)

============ ================================= ======================================
Function     inputs                            outputs
============ ================================= ======================================
``ode``      x_p, tau (m), W (6E)              xdot_p
``kin``      x_p, tau, W                       K (24E): kinematics of every site
``coupling`` x_p, tau                          K0 (24E), G (6E × 6E): site accelerations
                                               ``[a; alpha] = acc(K0) + G W``
============ ================================= ======================================

``G`` is the body's effective inverse inertia at the sites, ``J M⁻¹ Jᵀ``
reordered to the records' ``[linear; angular]`` / ``[f; n]`` layout: the
site accelerations are affine in the applied wrenches, exactly.

:class:`EquipmentSubsystem` (``x_e = [q_e; v_e]`` of one item)

============ ================================= ======================================
``ode``      x_e, K (24)                       xdot_e
``dissipation`` x_e                            P: power dissipated in its dampers
``wrench``   x_e, K                            W (6): the wrench on the body
``feedthrough`` x_e, K                         D (6 × 6): ∂W/∂[a_WS; alpha_WS]
============ ================================= ======================================
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca

from equipoise.system.assembly import System
from equipoise.dynamics import kernel as K
from equipoise.dynamics.functions import function_name
from equipoise.equipment.base import Equipment
from equipoise.model.description import Model
from equipoise.dynamics.records import KIN_SIZE, WRENCH_SIZE, AttachmentKinematics, Wrench

# slices of the accelerations inside the flat kinematics record
ACC_SLICE = slice(18, 24)  # [a_WS (3); alpha_WS (3)]


def site_wrenches(sites, W) -> dict:
    """``{site: Wrench}`` from the flat wrench vector (6 per item, in ``sites`` order); items on one site add."""
    out: dict[str, Wrench] = {}
    for k, s in enumerate(sites):
        w = Wrench.from_vector(W[WRENCH_SIZE * k:WRENCH_SIZE * (k + 1)])
        if s in out:  # several items on one site: wrenches add
            prev = out[s]
            w = Wrench(prev.f_W + w.f_W, prev.n_W + w.n_W)
        out[s] = w
    return out


@dataclass(frozen=True, eq=False)
class PrimarySubsystem:
    """The body alone, loaded by wrenches at the sites ``sites`` (one per item, in order)."""

    model: Model
    sites: tuple[str, ...]

    @classmethod
    def of(cls, system: System) -> "PrimarySubsystem":
        return cls(system.primary, tuple(e.site for e in system.equipment))

    @property
    def nx(self) -> int:
        return 2 * self.model.nq

    @cached_property
    def _sym(self):
        n = self.model.nq
        return ca.SX.sym("x_p", 2 * n), ca.SX.sym("tau", n), ca.SX.sym("W", WRENCH_SIZE * len(self.sites))

    @cached_property
    def _dynamics(self):
        """The accelerations and, from the same ABA pass, the stacked kinematics records of the sites."""
        x, tau, W = self._sym
        n = self.model.nq
        a, fk = K.forward_dynamics_kinematics(self.model, x[:n], x[n:], tau, wrenches=site_wrenches(self.sites, W))
        parts = [kin.to_vector() for kin in K.sites_kinematics(self.model, fk, self.sites)]
        return a, (ca.vertcat(*parts) if parts else ca.SX.zeros(0, 1))

    @cached_property
    def ode(self) -> ca.Function:
        x, tau, W = self._sym
        n = self.model.nq
        a, _ = self._dynamics
        return ca.Function("primary_ode", [x, tau, W], [ca.vertcat(x[n:], a)], ["x", "tau", "W"], ["xdot"])

    @cached_property
    def kin(self) -> ca.Function:
        x, tau, W = self._sym
        return ca.Function("primary_kin", [x, tau, W], [self._dynamics[1]], ["x", "tau", "W"], ["K"])

    @cached_property
    def coupling(self) -> ca.Function:
        x, tau, W = self._sym
        Kx = self._dynamics[1]
        acc = ca.vertcat(*[Kx[KIN_SIZE * k + ACC_SLICE.start:KIN_SIZE * k + ACC_SLICE.stop]
                           for k in range(len(self.sites))]) if self.sites else ca.SX.zeros(0, 1)
        G = ca.jacobian(acc, W)  # exact: the accelerations are affine in W
        zero = ca.DM.zeros(W.numel(), 1)
        return ca.Function("primary_coupling", [x, tau], [ca.substitute(Kx, W, zero), ca.substitute(G, W, zero)],
                           ["x", "tau"], ["K0", "G"])


@dataclass(frozen=True, eq=False)
class EquipmentSubsystem:
    """One item of equipment driven by its site's kinematics record.

    With ``parameters`` (names of the item's :meth:`~equipoise.equipment.Equipment.parameter_paths`),
    those parameters are appended to its state as constants (``x_e = [q_e; v_e; p]``,
    ``ṗ = 0``): one set of Functions, and one compiled co-simulation loop, serves
    every value, read from the state.
    """

    equipment: Equipment
    gravity: tuple[float, float, float]
    parameters: tuple[str, ...] = ()

    @classmethod
    def of(cls, system: System, name: str, *, parameters: tuple[str, ...] = ()) -> "EquipmentSubsystem":
        for e in system.equipment:
            if e.name == name:
                return cls(e, tuple(float(g) for g in system.primary.gravity), tuple(parameters))
        raise KeyError(f"no equipment '{name}'")

    @property
    def nx_own(self) -> int:
        """Size of the item's physical state ``[q_e; v_e]``."""
        return self.equipment.nx

    @property
    def nx(self) -> int:
        return self.equipment.nx + len(self.parameters)

    @cached_property
    def _sym(self):
        return ca.SX.sym("x_e", self.nx), ca.SX.sym("K", KIN_SIZE)

    @cached_property
    def _item(self) -> Equipment:
        """The item, its varied parameters read from the state's tail."""
        if not self.parameters:
            return self.equipment
        x, _ = self._sym
        n = self.nx_own
        return self.equipment.with_symbolic({k: x[n + j] for j, k in enumerate(self.parameters)})

    @cached_property
    def ode(self) -> ca.Function:
        x, Kv = self._sym
        n = self.nx_own
        xdot = self._item.rhs(x[:n], AttachmentKinematics.from_vector(Kv), gravity=self.gravity)
        xdot = ca.vertcat(xdot, ca.DM.zeros(len(self.parameters), 1))
        return ca.Function(function_name(self.equipment.name, "ode"), [x, Kv], [xdot], ["x", "K"], ["xdot"])

    @cached_property
    def _wrench_expr(self):
        x, Kv = self._sym
        return self._item.wrench(x[:self.nx_own], AttachmentKinematics.from_vector(Kv), gravity=self.gravity).to_vector()

    @cached_property
    def wrench(self) -> ca.Function:
        x, Kv = self._sym
        return ca.Function(function_name(self.equipment.name, "wrench"), [x, Kv], [self._wrench_expr], ["x", "K"], ["W"])

    @cached_property
    def feedthrough(self) -> ca.Function:
        x, Kv = self._sym
        D = ca.jacobian(self._wrench_expr, Kv[ACC_SLICE])
        return ca.Function(function_name(self.equipment.name, "feedthrough"), [x, Kv], [D], ["x", "K"], ["D"])

    @cached_property
    def dissipation(self) -> ca.Function:
        """``x_e -> P`` (W): the power dissipated in the item's dampers."""
        x, _ = self._sym
        return ca.Function(function_name(self.equipment.name, "dissipation"), [x],
                           [self._item.dissipation(x[:self.nx_own])], ["x"], ["P"])
