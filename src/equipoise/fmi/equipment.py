"""An item of equipment backed by an FMI 3 or FMI 2 co-simulation FMU: co-simulation only.

:class:`FmuEquipment` is an :class:`~equipoise.equipment.Equipment` without a tree of its own
(its dynamics are inside the FMU), so it assembles onto the body as nothing and has no
coordinates; the monolithic and driven solvers refuse it.  In co-simulation
(:class:`~equipoise.coupling.interface.Partition` asks :meth:`FmuEquipment.cosim_subsystem`)
it is stepped by :class:`FmuSubsystem`, whose Functions call the FMU (CasADi callbacks; see
:mod:`.unit` for how rollback works through state tokens).

Which schemes it runs under: every scheme that never steps it twice from one state (``zoh``),
always; the others (``extrapolate`` through its startup, ``iterate``, ``implicit``) only if the
FMU can get and set its state (:meth:`FmuSubsystem.check_scheme`, before any work starts).
``implicit`` takes the interface Jacobian from the FMU's directional derivatives when it
provides them, central differences otherwise (``jacobian`` in the run's equipment meta).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property

import casadi as ca
import numpy as np

from equipoise.dynamics.records import KIN_SIZE, WRENCH_SIZE
from equipoise.equipment.base import Equipment
from equipoise.errors import EquipoiseError, FmuError, RunError
from equipoise.fmi.names import INPUT_DERIVATIVE_ORDERS
from equipoise.fmi.spec import FmuSpec, fmu_spec
from equipoise.model.description import Model

ACC_SLICE = slice(18, 24)  # [a_WS; alpha_WS] inside the kinematics record


class FmuEquipment(Equipment):
    """Equipment ``name`` on ``site`` backed by the FMU at ``fmu`` with a checked mapping (see :mod:`.spec`)."""

    kind = "fmu"
    cosim_only = True

    def __init__(self, name: str, site: str, *, fmu, inputs: dict | None = None, outputs: dict | None = None,
                 energy: str | None = None, dissipated_work: str | None = None, start: dict | None = None,
                 jacobian: str = "auto", source: str | None = None, key: str = "fmu"):
        super().__init__(name, site)
        if jacobian not in ("auto", "finite-differences"):
            raise FmuError(f"{source or fmu}: {key}.jacobian: expected 'auto' or 'finite-differences', got {jacobian!r}")
        spec = fmu_spec(fmu, inputs=inputs, outputs=outputs, energy=energy, dissipated_work=dissipated_work,
                        start=start, source=source, key=key)
        # "finite-differences": ignore the FMU's directional derivatives (to check them, or where they are wrong)
        self.spec: FmuSpec = replace(spec, directional_derivatives=False) if jacobian != "auto" else spec

    def subtree(self, gravity) -> Model:
        return Model(f"{self.name}_fmu", (), (), ())

    def parameters(self) -> dict:
        sp = self.spec
        return {"fmu": str(sp.path), "fmi_version": str(sp.description.fmiVersion),
                "inputs": len(sp.input_vrs), "input_derivatives": sp.input_derivatives,
                "outputs": len(sp.output_vrs), "can_get_set_state": sp.can_get_set_state, "jacobian": sp.jacobian,
                "energy_output": sp.energy_vr is not None}

    def _refuse(self, *_, **__):
        raise FmuError(f"equipment '{self.name}' is an FMU: it runs only in co-simulation (cosimulate)")

    rhs = wrench = energy = accelerations = _refuse

    def cosim_subsystem(self, gravity) -> "FmuSubsystem":
        return FmuSubsystem(self, tuple(float(g) for g in gravity))


class _Call(ca.Callback):
    """A Python function of numeric arguments as a CasADi Function (evaluated in the VM, never compiled).

    CasADi turns an exception inside a callback into a bare ``RuntimeError``; so a failure is kept on
    ``owner.failure`` (the first one of the run) and the outputs become NaN: the master then stops on a
    non-finite state, and its diagnosis raises the kept error instead (:func:`equipoise.coupling.errors.diagnose`).
    NaN inputs (a run already failing) give NaN outputs without calling the FMU.
    """

    def __init__(self, name: str, sizes_in, sizes_out, fn, owner):
        ca.Callback.__init__(self)
        self._in, self._out, self._fn, self._owner = list(sizes_in), list(sizes_out), fn, owner
        self.construct(name, {})

    def get_n_in(self):
        return len(self._in)

    def get_n_out(self):
        return len(self._out)

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(*self._in[i])

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(*self._out[i])

    def eval(self, args):
        vals = [np.asarray(a, float) for a in args]
        out = None
        if all(np.all(np.isfinite(v)) for v in vals):
            try:
                out = self._fn(*vals)
            except EquipoiseError as exc:
                self._owner.failure = self._owner.failure or exc
            except Exception as exc:  # FMPy's own errors: the FMU failed
                self._owner.failure = self._owner.failure or RunError(
                    f"{self._owner.equipment.spec.path}: the FMU failed ({type(exc).__name__}: {exc})")
        if out is None:
            out = [np.full(s, np.nan) for s in self._out]
        return [ca.DM(np.asarray(v, float).reshape(s, order="F")) for v, s in zip(out, self._out)]


class _Numeric:
    """A callback that numeric arguments call directly (its errors raise as they are), symbolic ones as MX."""

    def __init__(self, call: _Call, fn):
        self.call, self.fn = call, fn

    def __call__(self, *args):
        if any(isinstance(a, (ca.MX, ca.SX)) for a in args):
            return self.call(*args)
        return ca.DM(self.fn(*[np.asarray(a, float) for a in args])[0])


def _monomials(nodes) -> np.ndarray:
    """``M[j, k]``: the coefficient of ``σ^k`` in the Lagrange basis polynomial ``ℓ_j`` on ``nodes``."""
    nodes = [float(s) for s in nodes]
    M = np.zeros((len(nodes), INPUT_DERIVATIVE_ORDERS + 1))
    for j, sj in enumerate(nodes):
        p = np.poly1d([1.0])
        for i, si in enumerate(nodes):
            if i != j:
                p = p * np.poly1d([1.0, -si]) / (sj - si)
        c = p.coeffs[::-1]
        M[j, :min(len(c), M.shape[1])] = c[:M.shape[1]]
    return M


class FmuSubsystem:
    """The co-simulation face of an :class:`FmuEquipment` (what :class:`~.coupling.interface.Partition` steps).

    Its state inside the master's ``z`` is one number, the FMU state's token (:mod:`.unit`), and its
    quadrature the FMU's dissipated work (zero without such an output).  One FMU instance per subsystem.
    """

    opaque = True
    nx = 1

    def __init__(self, equipment: FmuEquipment, gravity):
        self.equipment, self.gravity = equipment, gravity
        self._functions: dict = {}

    @cached_property
    def unit(self):
        from equipoise.fmi.unit import FmuUnit

        return FmuUnit(self.equipment.spec, instance_name=self.equipment.name)

    # -- what the master asks ----------------------------------------------------------
    def check_scheme(self, scheme) -> None:
        """Refuse a scheme that would step the FMU again from an earlier state when it cannot restore one."""
        sp = self.equipment.spec
        if sp.can_get_set_state or (scheme.passes == 1 and scheme.degree == 0):
            return
        raise FmuError(f"{sp.path}: equipment '{self.equipment.name}': scheme {scheme.label} steps the FMU again "
                       "from an earlier state (iterations, or its startup steps), but the FMU cannot get and set "
                       "its state (canGetAndSetFMUState is false); use zoh")

    failure = None  # the first error inside a callback of this run (see _Call)

    def initial_state(self) -> np.ndarray:
        self.failure = None
        return np.array([float(self.unit.restart())])

    @cached_property
    def ode(self) -> ca.Function:
        """Zero: the FMU's dynamics are hidden (the divergence diagnosis then finds no stepper limit here)."""
        x, K = ca.SX.sym("x", 1), ca.SX.sym("K", KIN_SIZE)
        return ca.Function(f"{self.equipment.name}_ode", [x, K], [ca.SX.zeros(1)])

    @cached_property
    def wrench(self) -> _Numeric:
        def fn(x, K):
            return [self.unit.wrench(x.ravel()[0], K.ravel())]

        return _Numeric(_Call(f"{self.equipment.name}_fmu_wrench", [(1, 1), (KIN_SIZE, 1)], [(WRENCH_SIZE, 1)], fn,
                              self), fn)

    @cached_property
    def feedthrough(self) -> _Numeric:
        def fn(x, K):
            return [self.unit.feedthrough(x.ravel()[0], K.ravel(), ACC_SLICE)]

        return _Numeric(_Call(f"{self.equipment.name}_fmu_feedthrough", [(1, 1), (KIN_SIZE, 1)], [(6, 6)], fn, self),
                        fn)

    def energy(self, tokens, K) -> np.ndarray | None:
        """The item's energy (J) at each column (token, kinematics), or ``None`` without an energy output."""
        if self.equipment.spec.energy_vr is None:
            return None
        tokens, K = np.asarray(tokens, float).reshape(-1), np.asarray(K, float).reshape(KIN_SIZE, -1)
        out = [self.unit.energy(t, K[:, j]) for j, t in enumerate(tokens)]
        return None if any(e is None for e in out) else np.array(out)

    def step_function(self, nodes: tuple[float, ...]) -> ca.Function:
        """``(xa [token; w_diss], K_nodes (24 × len(nodes)), H) -> xa``: one communication step of the FMU with
        the input polynomial through ``nodes`` (its value and, where the FMU takes them, its time derivatives
        at the step's start)."""
        if nodes not in self._functions:
            M, nn = _monomials(nodes), len(nodes)
            fact = np.cumprod([1.0] + list(range(1, INPUT_DERIVATIVE_ORDERS + 1)))

            def step(xa, Kn, H):
                h = float(H.ravel()[0])
                C = (Kn.reshape(KIN_SIZE, nn, order="F") @ M).T * (fact / h ** np.arange(len(fact)))[:, None]
                tok = self.unit.step(xa.ravel()[0], C, h)
                return [np.array([float(tok), self.unit.dissipated(tok)])]

            tag = "_".join(f"{s:+g}".replace("+", "p").replace("-", "m").replace(".", "_") for s in nodes)
            self._functions[nodes] = _Call(f"{self.equipment.name}_fmu_step_{tag}", [(2, 1), (KIN_SIZE * nn, 1), (1, 1)],
                                           [(2, 1)], step, self)
        return self._functions[nodes]
