"""Compiled ``casadi.Function``s of an assembled system (the monolithic reference).

For a :class:`~equipoise.system.assembly.System` with ``n = nq`` coordinates,
``m = primary nq`` actuated coordinates and ``E`` items of equipment:

=========== ================= ===================================================
name        inputs            outputs
=========== ================= ===================================================
``ode``     x (2n), tau (m)   xdot (2n)
``outputs`` x, tau            a (n), wrenches (6E): each item's wrench on the body
``energy``  x                 T, V, P_diss (kinetic, potential, dissipated power)
=========== ================= ===================================================

The expressions are built once on ``SX`` symbols from the one kernel.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import casadi as ca

from equipoise.system.assembly import System
from equipoise.dynamics import kernel as K


@dataclass(frozen=True, eq=False)
class SystemFunctions:
    """The monolithic system's Functions (see the module docstring)."""

    system: System

    @classmethod
    def of(cls, system: System) -> "SystemFunctions":
        """The Functions of ``system``, built once for the last few systems used (systems are immutable)."""
        return _functions_of(system)

    @cached_property
    def _symbols(self):
        n, m = self.system.nq, self.system.primary.nq
        return ca.SX.sym("x", 2 * n), ca.SX.sym("tau", m)

    def _tau_full(self, tau):
        n, m = self.system.nq, self.system.primary.nq
        return ca.vertcat(tau, ca.DM.zeros(n - m, 1)) if n > m else tau

    @cached_property
    def _dynamics(self):
        """The accelerations and the bodies' kinematics, from one ABA pass over the assembled tree."""
        x, tau = self._symbols
        M = self.system.model
        n = M.nq
        return K.forward_dynamics_kinematics(M, x[:n], x[n:], self._tau_full(tau))

    @cached_property
    def ode(self) -> ca.Function:
        x, tau = self._symbols
        n = self.system.nq
        a, _ = self._dynamics
        return ca.Function("ode", [x, tau], [ca.vertcat(x[n:], a)], ["x", "tau"], ["xdot"])

    def wrench_expr(self, x, a, fk=None):
        """Each item's wrench on the body (6E×1), from the assembled state and accelerations.

        ``fk``: the assembled tree's :class:`~equipoise.dynamics.kernel.BodyKinematics` at ``(x, a)``
        if the caller has it (the sites are read from it); otherwise one forward pass is made here.
        """
        sysm = self.system
        M = sysm.model
        n = sysm.nq
        q, v = x[:n], x[n:]
        if fk is None:
            fk = K.forward_kinematics(M, q, v, a)
        # the assembled tree keeps the primary's bodies and sites, so its pass serves the sites
        kins = K.sites_kinematics(M, fk, [e.site for e in sysm.equipment])
        ws = []
        for e, kin in zip(sysm.equipment, kins):
            s = sysm.equipment_slice(e.name)
            x_e = ca.vertcat(q[s], v[s])
            ws.append(e.wrench(x_e, kin, a_e=a[s], gravity=sysm.primary.gravity).to_vector())
        return ca.vertcat(*ws) if ws else ca.DM.zeros(0, 1)

    @cached_property
    def outputs(self) -> ca.Function:
        x, tau = self._symbols
        a, fk = self._dynamics
        return ca.Function("outputs", [x, tau], [a, self.wrench_expr(x, a, fk)], ["x", "tau"], ["a", "wrenches"])

    @cached_property
    def energy(self) -> ca.Function:
        x, _ = self._symbols
        M = self.system.model
        n = M.nq
        q, v = x[:n], x[n:]
        return ca.Function("energy", [x], [K.kinetic_energy(M, q, v), K.potential_energy(M, q),
                                           K.dissipated_power(M, v)], ["x"], ["T", "V", "P_diss"])


@lru_cache(maxsize=16)  # a System hashes by identity; a bounded cache, so systems are not kept forever
def _functions_of(system: System) -> SystemFunctions:
    return SystemFunctions(system)
