"""What a co-simulation master sees of the subsystems: steppers over polynomial inputs.

A :class:`Partition` splits an assembled :class:`~equipoise.system.assembly.System`
into the body (:class:`~equipoise.system.subsystems.PrimarySubsystem`) and one
:class:`~equipoise.system.subsystems.EquipmentSubsystem` per item.  Each subsystem
keeps its *own* stepper — an explicit Runge–Kutta tableau and a number of
internal sub-steps per macro step — and sees only its input record as a
polynomial in time over the macro step:

* the body: the stacked wrenches ``W(σ)`` (6E);
* item ``i``: its site's kinematics ``K_i(σ)`` (24);

with ``σ = (t − T_n)/H`` and the polynomial given by its values at nodes
``σ_j`` (Lagrange form, :func:`lagrange_weights`).  The body's actuator
input ``τ(σ)`` is a quadratic through its values at :data:`TAU_NODES`
(``0, ½, 1``), so a time-varying input is continuous across macro steps and
the exchanged records stay consistent with it.  Nodes ``0, −1, −2, …``
are past communication points, node ``1`` is the end of the macro step.
Each RK stage of a subsystem's tableau
(:func:`~equipoise.integrate.steppers.explicit_rk`) reads its input at its own stage
time; each subsystem is augmented with its energy quadratures.

Plant part of the master's packed state ``z`` (history follows, see
:mod:`.schemes`)::

    z = [ x_p (2 m) | w_diss_p, w_in_p | x_e1 (nx_1), w_diss_1 | x_e2 ... | history ]

``w_diss`` is the work dissipated by the subsystem's dampers (J) and
``w_in`` the actuator work ``∫ τ·v dt`` (J): they make every run's energy
balance checkable.

A partition built with ``power=True`` also integrates the power each side
sees through its couplings (the energy-conserving step control of
:mod:`.ecco` reads them): the body ``e_p = ∫ Σ W_i(σ)·V_i(x_p) dt`` (its input
wrench against its own site twist) after ``w_in``, and each item ``e_i = −∫
W_i(x_e, K_i(σ))·V_i(K_i(σ)) dt`` (its own wrench against its input twist)
after its ``w_diss``.  With an exact exchange the two cancel; their sum over
a macro step is its energy residual (J).  Without ``power`` the layout and
the steps are exactly the above.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.dynamics import kernel as Kern
from equipoise.dynamics.functions import function_name
from equipoise.integrate.steppers import explicit_rk
from equipoise.integrate.tableau import RK4, ButcherTableau, resolve_tableau
from equipoise.dynamics.records import KIN_SIZE, WRENCH_SIZE
from equipoise.errors import InputError
from equipoise.system.subsystems import ACC_SLICE, EquipmentSubsystem, PrimarySubsystem


TAU_NODES = (0.0, 0.5, 1.0)
TWIST_SLICE = slice(12, 18)  # [v_WS; w_WS] inside a kinematics record  # the body's input over a macro step: a quadratic through these values


def tau_nodes(tau_of_t, T: np.ndarray, H: float) -> np.ndarray:
    """The macro-step input ``[τ(T_n); τ(T_n + H/2); τ(T_n + H)]`` (3m × len(T)) from ``tau_of_t(times) (m × k)``."""
    T = np.asarray(T, float).reshape(-1)
    return np.vstack([tau_of_t(T + s * H) for s in TAU_NODES])


def lagrange_weights(nodes, sigma):
    """Lagrange basis ``ℓ_j(σ)`` on the distinct ``nodes`` (numbers), as a column (SX or float)."""
    nodes = [float(s) for s in nodes]
    if len(set(nodes)) != len(nodes):
        raise ValueError(f"interpolation nodes must be distinct, got {nodes}")
    out = []
    for j, sj in enumerate(nodes):
        w = 1
        for i, si in enumerate(nodes):
            if i != j:
                w = w * (sigma - si) / (sj - si)
        out.append(w)
    return ca.vertcat(*out) if isinstance(sigma, (ca.SX, ca.MX)) else np.array(out, float)


@dataclass(frozen=True)
class SubsystemMethod:
    """How one subsystem is stepped: a tableau and ``substeps`` internal steps per macro step, or its own
    step ``dt`` (s; then ``ceil(H / dt)`` sub-steps of a macro step ``H``, see :meth:`for_step`).

    Multirate: each sub-step's RK stages read the subsystem's input polynomial at their own times, so
    a stiff item takes small steps inside the body's macro step at no cost in the exchange's order.
    """

    tableau: ButcherTableau = RK4
    substeps: int = 1
    dt: float | None = None

    def __post_init__(self):
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {self.substeps}")
        if self.dt is not None and not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"a subsystem's dt must be finite and > 0, got {self.dt}")
        if self.dt is not None and self.substeps != 1:
            raise ValueError("give a subsystem either substeps or its own dt, not both")

    def for_step(self, H: float) -> "SubsystemMethod":
        """This method with its own ``dt`` turned into sub-steps of the macro step ``H`` (none longer than ``dt``)."""
        if self.dt is None:
            return self
        return SubsystemMethod(self.tableau, max(int(np.ceil(H / self.dt * (1 - 1e-12))), 1))


def subsystem_method(method) -> SubsystemMethod:
    """A subsystem's stepper from a fixed-step method's name, a tableau, or a :class:`SubsystemMethod`."""
    return method if isinstance(method, SubsystemMethod) else SubsystemMethod(resolve_tableau(method))


def _substepped(ode, method: SubsystemMethod, y, U, nodes, H):
    """``method.substeps`` RK steps of ``ode(y, u)`` over ``[0, H]``, ``u(σ) = U ℓ(σ)`` at every stage.

    The stage times ``σ = (j + c_i)/substeps`` are numbers, so the Lagrange
    weights are constants (a stage at a node reads that node's record as is).
    """
    s, h, cache_u = method.substeps, H / method.substeps, {}

    def u_at(sigma):
        if sigma not in cache_u:
            cache_u[sigma] = ca.mtimes(U, ca.DM(lagrange_weights(nodes, sigma)))
        return cache_u[sigma]

    c = method.tableau.c
    for j in range(s):  # the step's own sub-steps: a short, fixed unroll inside the step Function
        y = explicit_rk(lambda i, yi, j=j: ode(yi, u_at((j + float(c[i])) / s), (j + float(c[i])) / s), y, h,
                        method.tableau)
    return y


class Partition:
    """The body and its items as separately stepped subsystems (see the module docstring)."""

    def __init__(self, system: System, *, primary: SubsystemMethod = SubsystemMethod(),
                 equipment: SubsystemMethod = SubsystemMethod(), parameters: tuple[str, ...] = (),
                 power: bool = False):
        if not system.equipment:
            raise ValueError("co-simulation needs at least one item of equipment")
        if primary.dt is not None or equipment.dt is not None:
            raise ValueError("a partition's methods take substeps; resolve a method's own dt with "
                             "SubsystemMethod.for_step(H)")
        self.system = system
        self.power = bool(power)
        extra = 1 if self.power else 0
        self.parameters = tuple(parameters)
        per_item = _parameters_per_item(system, self.parameters)
        self.primary = PrimarySubsystem.of(system)
        # an item may bring its own subsystem (an FMU: its state held outside z, behind a token)
        self.items = tuple(e.cosim_subsystem(system.primary.gravity) if hasattr(e, "cosim_subsystem")
                           else EquipmentSubsystem.of(system, e.name, parameters=per_item[e.name])
                           for e in system.equipment)
        self.opaque = any(getattr(it, "opaque", False) for it in self.items)
        self.sym = ca.MX if self.opaque else ca.SX  # an opaque item's Functions are callbacks: MX, never compiled
        if self.power and self.opaque:
            raise InputError("energy-controlled stepping integrates each item's power bond inside its step; an FMU "
                             "item's step is its own: use fixed macro steps with an FMU")
        self.primary_method = primary
        self.equipment_method = equipment
        self.m = system.primary.nq
        self.E = len(self.items)
        # plant layout inside z
        self.xp_slice = slice(0, 2 * self.m)
        self.wp_slice = slice(2 * self.m, 2 * self.m + 2)
        self.primary_block = slice(0, 2 * self.m + 2 + extra)  # x_p, w_diss, w_in (, e_p)
        off, slices, blocks = 2 * self.m + 2 + extra, [], []
        for it in self.items:
            slices.append((slice(off, off + it.nx), off + it.nx))  # (x_e, index of w_diss)
            blocks.append(slice(off, off + it.nx + 1 + extra))  # x_e, w_diss (, e_i)
            off += it.nx + 1 + extra
        self.item_slices = tuple(slices)
        self.item_blocks = tuple(blocks)
        self.n_plant = off
        # where each varied parameter sits in z: the tail of its item's state
        where = {}
        for e, it, (sl, _) in zip(system.equipment, self.items, slices):
            for j, par in enumerate(getattr(it, "parameters", ())):
                where[f"{e.name}.{par}"] = sl.start + it.nx_own + j
        self.parameter_index = np.array([where[n] for n in self.parameters], dtype=int)
        self._functions: dict = {}

    @classmethod
    def of(cls, system: System, *, primary: SubsystemMethod = SubsystemMethod(),
           equipment: SubsystemMethod = SubsystemMethod(), parameters: tuple[str, ...] = (),
           power: bool = False) -> "Partition":
        """The partition of ``system`` with these methods, built once for the last few used (systems are
        immutable), so that repeated runs reuse its compiled Functions.

        ``parameters`` (``<item>.<parameter>``, e.g. ``smd.k``) are carried in the
        packed state instead of being constants of the Functions: set them per run
        with ``plant_state(x0, p)``.  ``power``: integrate each side's bond power (see the module docstring).
        """
        return _partition_of(system, primary, equipment, tuple(parameters), bool(power))

    # -- sizes -----------------------------------------------------------------
    @property
    def nW(self) -> int:
        return WRENCH_SIZE * self.E

    @property
    def nK(self) -> int:
        return KIN_SIZE * self.E

    @cached_property
    def acc_selector(self) -> ca.DM:
        """``S`` (24E × 6E): puts stacked site accelerations into the acceleration slots of ``K``."""
        S = np.zeros((self.nK, self.nW))
        for k in range(self.E):
            for j in range(6):
                S[KIN_SIZE * k + ACC_SLICE.start + j, WRENCH_SIZE * k + j] = 1.0
        return ca.DM(S)

    # -- steppers over polynomial inputs ---------------------------------------
    def cached(self, key, build):
        """``build()`` once per ``key`` for this partition (compiled Functions live as long as it does)."""
        if key not in self._functions:
            self._functions[key] = build()
        return self._functions[key]

    def primary_step(self, nodes: tuple[float, ...]) -> ca.Function:
        """``(xa_p [x_p; w_diss; w_in], W_nodes (6E × len(nodes)), tau (3m, at TAU_NODES), H) -> xa_p`` after one
        macro step."""
        return self.cached(("primary_step", nodes), lambda: self._primary_step(nodes))

    def _primary_step(self, nodes):
        m, nn = self.m, len(nodes)
        xa, Wn = ca.SX.sym("xa_p", self.primary_block.stop), ca.SX.sym("W_nodes", self.nW * nn)
        tau, H = ca.SX.sym("tau", 3 * m), ca.SX.sym("H")
        model = self.system.primary
        tau_nodes_ = ca.reshape(tau, m, len(TAU_NODES))

        def ode(y, W, sigma):
            v = y[m:2 * m]
            tau_s = ca.mtimes(tau_nodes_, ca.DM(lagrange_weights(TAU_NODES, sigma)))
            rates = [self.primary.ode(y[:2 * m], tau_s, W), Kern.dissipated_power(model, v),
                     ca.dot(tau_s, v) if m else 0]
            if self.power:  # the input wrench against the body's own site twist (kin shares ode's ABA under cse)
                Kb = self.primary.kin(y[:2 * m], tau_s, W)
                rates.append(sum(ca.dot(W[WRENCH_SIZE * i:WRENCH_SIZE * (i + 1)],
                                        Kb[KIN_SIZE * i + TWIST_SLICE.start:KIN_SIZE * i + TWIST_SLICE.stop])
                                 for i in range(self.E)))
            return ca.vertcat(*rates)

        out = _substepped(ode, self.primary_method, xa, ca.reshape(Wn, self.nW, nn), nodes, H)
        return ca.Function("primary_step", [xa, Wn, tau, H], [out])

    def item_step(self, i: int, nodes: tuple[float, ...]) -> ca.Function:
        """``(xa_e [x_e; w_diss], K_nodes (24 × len(nodes)), H) -> xa_e`` for item ``i``."""
        return self.cached(("item_step", i, nodes), lambda: self._item_step(i, nodes))

    def _item_step(self, i, nodes):
        it, nn = self.items[i], len(nodes)
        if getattr(it, "opaque", False):
            return it.step_function(nodes)
        blk = self.item_blocks[i]
        xa, Kn, H = ca.SX.sym("xa_e", blk.stop - blk.start), ca.SX.sym("K_nodes", KIN_SIZE * nn), ca.SX.sym("H")

        def ode(y, Kv, sigma):
            x = y[:it.nx]
            rates = [it.ode(x, Kv), it.dissipation(x)]
            if self.power:  # the item's own wrench (on the body) against its input twist
                rates.append(-ca.dot(it.wrench(x, Kv), Kv[TWIST_SLICE]))
            return ca.vertcat(*rates)

        out = _substepped(ode, self.equipment_method, xa, ca.reshape(Kn, KIN_SIZE, nn), nodes, H)
        return ca.Function(function_name(it.equipment.name, "step"), [xa, Kn, H], [out])

    # -- packing -----------------------------------------------------------------
    def plant_state(self, x0, p=None) -> np.ndarray:
        """Packed plant part of ``z`` from an assembled state ``[q; v]`` (quadratures zero) and the values
        ``p`` of :attr:`parameters` (by default the system's own)."""
        q_p, v_p, parts = self.system.split_state(np.asarray(x0, float).reshape(-1))
        quad = [0.0] * (1 + self.power)
        out = [q_p, v_p, [0.0] + quad]
        for e, it, xe in zip(self.system.equipment, self.items, parts):
            if getattr(it, "opaque", False):
                out += [it.initial_state(), quad]
            else:
                out += [xe, [parameter_value(e, k) for k in it.parameters], quad]
        z = np.concatenate([np.asarray(a, float).reshape(-1) for a in out])
        if p is not None:
            z[self.parameter_index] = np.asarray(p, float).reshape(len(self.parameters))
        return z

    def check_scheme(self, scheme) -> None:
        """Raise if an item cannot run under ``scheme`` (an FMU that cannot restore its state, under a scheme that
        rolls back)."""
        for it in self.items:
            if hasattr(it, "check_scheme"):
                it.check_scheme(scheme)

    def opaque_energy(self, Zp, Kn):
        """The energy (J) of the opaque items at each column (plant ``Zp``, kinematics ``Kn``): zeros when there are
        none, ``None`` when one of them does not report its energy."""
        total = np.zeros(Zp.shape[1])
        for i, (it, (s, _)) in enumerate(zip(self.items, self.item_slices)):
            if getattr(it, "opaque", False):
                e = it.energy(Zp[s][0], Kn[KIN_SIZE * i:KIN_SIZE * (i + 1)])
                if e is None:
                    return None
                total = total + e
        return total

    def split(self, zp):
        """``(x_p, [x_e ...])`` from the plant part of ``z`` (NumPy or CasADi, columns kept)."""
        return zp[self.xp_slice], [zp[s] for s, _ in self.item_slices]

    def assembled_states(self, Zp: np.ndarray) -> np.ndarray:
        """Assembled states ``[q; v]`` (nx × N) from plant columns ``Zp``."""
        m, sysm = self.m, self.system
        X = np.zeros((sysm.nx, Zp.shape[1]))
        X[:m], X[sysm.nq:sysm.nq + m] = Zp[:m], Zp[m:2 * m]
        for e, it, (s, _) in zip(sysm.equipment, self.items, self.item_slices):
            c = sysm.equipment_slice(e.name)
            xe = Zp[s]
            X[c], X[sysm.nq + c.start:sysm.nq + c.stop] = xe[:e.nq], xe[e.nq:2 * e.nq]
        return X

    def quadratures(self, Zp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dissipated work (all subsystems) and actuator work along the run (J)."""
        w_diss = Zp[self.wp_slice.start] + sum(Zp[j] for _, j in self.item_slices)
        return w_diss, Zp[self.wp_slice.start + 1]

    def coupling_energies(self, Zp):
        """``(e_p, e_e)``: the energy through the couplings as the body and as the items see it (J, summed over
        items), along the run; a ``power=True`` partition only."""
        if not self.power:
            raise ValueError("coupling energies need a partition built with power=True")
        return Zp[self.primary_block.stop - 1], sum(Zp[b.stop - 1] for b in self.item_blocks)


def parameter_value(item, name: str) -> float:
    """The value of ``item``'s varied parameter ``name`` as its subtree holds it (a body mass, a spring's k or c)."""
    kind, element = item.parameter_paths()[name]
    tree = item.tree((0.0, 0.0, 0.0))
    if kind == "mass":
        return float(next(b.inertial.mass for b in tree.bodies if b.name == element))
    spring = next(j.spring for j in tree.joints if j.name == element)
    return float(getattr(spring, kind)) if spring is not None else 0.0


def _parameters_per_item(system: System, names: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    """``{item: (parameter, ...)}`` from ``<item>.<parameter>`` names, each checked against the item."""
    by_name = {e.name: e for e in system.equipment}
    out: dict[str, list[str]] = {e.name: [] for e in system.equipment}
    if len(set(names)) != len(names):
        raise InputError(f"co-simulation parameters: each name once, got {', '.join(names)}")
    for full in names:
        item, _, par = str(full).partition(".")
        if item not in by_name:
            raise InputError(f"co-simulation parameter '{full}': no equipment '{item}' "
                             f"(have {', '.join(by_name)})")
        paths = by_name[item].parameter_paths()
        if par not in paths:
            raise InputError(f"co-simulation parameter '{full}': '{item}' can vary {', '.join(paths) or 'nothing'}")
        out[item].append(par)
    return {k: tuple(v) for k, v in out.items()}


@lru_cache(maxsize=16)  # a System hashes by identity; bounded, so systems are not kept forever
def _partition_of(system: System, primary: SubsystemMethod, equipment: SubsystemMethod,
                  parameters: tuple[str, ...] = (), power: bool = False) -> Partition:
    return Partition(system, primary=primary, equipment=equipment, parameters=parameters, power=power)
