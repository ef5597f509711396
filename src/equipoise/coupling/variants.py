"""Many co-simulation variants of one system, built and compiled once.

The varied equipment parameters (``<item>.<parameter>``, as
:func:`~equipoise.simulation.batch.simulate_batch` names them: ``smd.k``,
``smd.mass``) ride in each item's state as constants (see
:class:`~equipoise.system.subsystems.EquipmentSubsystem`), so the scheme's
macro step, its start-up block and the generated C loop are built once and
every variant is a new initial state.  Each variant gets the same checks as
:func:`~equipoise.coupling.master.cosimulate` (non-finite states, the energy
balance with that variant's own energy, the interface residual, the scheme's
tolerance), and a failed variant raises its typed error, with a note naming
the variant and its values.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from equipoise.codegen.fastmap import make_map
from equipoise.coupling.interface import Partition, SubsystemMethod, subsystem_method
from equipoise.coupling.labels import resolve_scheme
from equipoise.coupling.checks import check_run
from equipoise.coupling.master import _loop, initial_exchange, run_packed
from equipoise.coupling.schemes import CouplingScheme
from equipoise.dynamics import kernel as K
from equipoise.errors import EquipoiseError, InputError
from equipoise.integrate.tableau import ButcherTableau
from equipoise.integrate.time_grid import time_grid
from equipoise.simulation.batch import BatchResult, _variant_table, parameter_overrides
from equipoise.system.assembly import System
from equipoise.system.inputs import check_state, check_tau
from equipoise.system.monolithic import SystemFunctions


@dataclass(frozen=True, eq=False)
class CosimVariants:
    """One system's co-simulation for any values of ``names``: ``run(x0, values)`` → assembled states.

    Build it once (:meth:`of`); every :meth:`run` reuses the compiled loop.
    """

    system: System
    names: tuple[str, ...]
    scheme: CouplingScheme
    partition: Partition
    compile: bool | None

    @classmethod
    def of(cls, system: System, names: Sequence[str], *, scheme: str | CouplingScheme = "implicit",
           primary: str | ButcherTableau | SubsystemMethod = "rk4",
           equipment: str | ButcherTableau | SubsystemMethod = "rk4", compile: bool | None = None) -> "CosimVariants":
        names = tuple(str(n) for n in names)
        part = Partition.of(system, primary=subsystem_method(primary), equipment=subsystem_method(equipment),
                            parameters=names)
        if part.opaque:
            raise InputError("co-simulation variants run one compiled loop, which an FMU item cannot join (its "
                             "state lives in the FMU); run cosimulate once per variant")
        return cls(system, names, resolve_scheme(scheme), part, compile)

    def _energy(self):
        """``(x, p) -> (T, V)`` of the assembled system with the varied parameters symbolic, over columns."""
        def build():
            p, over = parameter_overrides(self.system, self.names)
            model = self.system.model.with_symbolic(over)
            n = self.system.nq
            x = ca.SX.sym("x", 2 * n)
            f = ca.Function("energy_p", [x, p], [K.kinetic_energy(model, x[:n], x[n:]),
                                                 K.potential_energy(model, x[:n])])
            return make_map(f, compile=self.compile)
        return self.partition.cached(("variants", "energy", self.names), build)

    def run(self, x0, values, *, t_end: float, dt: float, tau=None, where: str = "variant") -> np.ndarray:
        """Assembled states ``[q; v]`` (nx × len(time_grid(t_end, dt))) of one variant.

        ``values`` holds one number per name, in :attr:`names` order, checked as the
        items' own constructors check them (a mass > 0, k and c >= 0); ``tau`` is
        constant (a time-varying input needs :func:`~equipoise.coupling.master.cosimulate`).
        A failed variant raises the run's :class:`~equipoise.coupling.errors.CouplingError`,
        with a note naming ``where`` and the values.
        """
        part, scheme, system = self.partition, self.scheme, self.system
        p = np.asarray(values, float).reshape(len(self.names))
        _variant_table(system, {n: [v] for n, v in zip(self.names, p)})
        x0 = check_state(x0, system.nx)
        tau_c = check_tau(tau, system.primary.nq)
        t = time_grid(t_end, dt)
        N = t.size - 1
        try:
            W0, K0 = initial_exchange(part, x0, tau_c, scheme=scheme.label, p=p)
            z = scheme.initial_state(part, x0, W0, K0)
            z[part.parameter_index] = p
            Tau = np.tile(tau_c, 3)
            n_b = min(scheme.degree, N)
            ZD, unchecked = run_packed(part, scheme, z, N, dt, block=scheme.startup_block(part, n_b) if n_b else None,
                                 tau_block=np.tile(Tau, n_b), run=self.loop if N > n_b else None, tau_run=Tau,
                                 where=f"{scheme.label}, {where}")
            energy = self._energy()

            def energy_of(X):
                T, V = energy(X, np.repeat(p[:, None], X.shape[1], axis=1))
                return np.asarray(T, float).ravel(), np.asarray(V, float).ravel()

            X = check_run(part, scheme, None, t, ZD, tau_c, dt, energy_of=energy_of, unchecked=unchecked)[0]
        except EquipoiseError as exc:
            exc.add_note(f"in {where}: {', '.join(f'{n} = {v:g}' for n, v in zip(self.names, p))}")
            raise
        return X

    @property
    def loop(self):
        """The compiled loop of the regular macro steps (built on first use)."""
        return _loop(self.partition, self.scheme, self.compile)


def cosimulate_batch(system: System, x0=None, *, variants: Mapping[str, Sequence[float]], t_end: float,
                     dt: float, scheme: str | CouplingScheme = "implicit", tau=None,
                     primary: str | ButcherTableau | SubsystemMethod = "rk4",
                     equipment: str | ButcherTableau | SubsystemMethod = "rk4",
                     compile: bool | None = None) -> BatchResult:
    """Co-simulate every variant (equal-length arrays in ``variants``), one compiled loop for all.

    The counterpart of :func:`~equipoise.simulation.batch.simulate_batch` for
    co-simulation: ``x0`` is one initial state (nx) or one per variant (B × nx),
    by default the system's own; ``tau`` is constant.  The first variant that
    fails raises its typed error, naming the variant.
    """
    names = list(variants)
    if not names:
        raise InputError("cosimulate_batch: variants is empty (name at least one parameter)")
    P = _variant_table(system, variants)
    B, nx = P.shape[0], system.nx
    X0 = np.asarray(system.initial_state() if x0 is None else x0, float)
    if X0.ndim == 2 and X0.shape[0] == B:
        X0 = check_state(X0, B * nx, what="x0", alternatives=f" ({nx},) or ({B}, {nx})").reshape(B, nx)
    else:
        X0 = np.repeat(check_state(X0, nx, alternatives=f", or one state per variant ({B}, {nx})")[None, :], B, axis=0)
    runner = CosimVariants.of(system, names, scheme=scheme, primary=primary, equipment=equipment, compile=compile)
    t = time_grid(t_end, dt)
    out = np.empty((B, nx, t.size))
    wall = _time.perf_counter()
    for b in range(B):
        out[b] = runner.run(X0[b], P[b], t_end=t_end, dt=dt, tau=tau, where=f"variant {b}")
    wall = _time.perf_counter() - wall
    return BatchResult(t, out, {k: P[:, i] for i, k in enumerate(names)}, system.coordinate_names, wall,
                       bool(runner.loop.compiled))
