"""One running instance of an FMI 3 or FMI 2 co-simulation FMU, its states named by integer tokens.

The co-simulation master's macro step is a pure function of its packed state ``z``; an FMU's
state lives inside the FMU.  :class:`FmuUnit` bridges the two: every state the FMU reaches
gets a *token* (an integer, held as a float in ``z``), and every call names the token it starts
from.  An FMU that can get and set its state (``canGetAndSetFMUState``) is put back into any
recent token's state (:meth:`goto`), so a scheme may roll a step back and redo it; one that
cannot only ever moves forward from its current token, and a call from another token raises
:class:`~equipoise.errors.FmuError`.

FMPy is imported here, lazily: importing equipoise does not need it.
"""

from __future__ import annotations

import weakref
from collections import OrderedDict

import numpy as np

from equipoise.errors import FmuError, RunError



class FmuUnit:
    """An instantiated FMU (see the module docstring); ``spec`` is the item's :class:`~.equipment.FmuSpec`."""

    def __init__(self, spec, *, instance_name: str):
        from fmpy import extract

        self.spec = spec
        self._dir = extract(str(spec.path))
        try:
            self._fmu = _Fmi3(spec, self._dir, instance_name) if spec.fmi_version == 3 else \
                _Fmi2(spec, self._dir, instance_name)
        except Exception as exc:  # the FMU's own failure to load or start: a run that cannot go on
            raise RunError(f"{spec.path}: the FMU failed to start ({type(exc).__name__}: {exc})") from None
        weakref.finalize(self, _close, self._fmu, self.__dict__)  # the instance and its states go with the unit
        self._states: OrderedDict[int, object] = OrderedDict()
        self._times: dict[int, float] = {}
        self._energy: dict[int, tuple[bytes, float]] = {}
        self._child: dict[int, int] = {}  # start token -> the latest step's result
        self._next, self._current = 0, -1
        self.initial = self._new_token(0.0)

    # -- tokens ------------------------------------------------------------------
    def _new_token(self, time: float) -> int:
        tok = self._next
        self._next += 1
        self._times[tok] = time
        if self.spec.can_get_set_state:
            self._states[tok] = self._fmu.get_state()
        self._current = tok
        return tok

    def _forget(self, tok: int) -> None:
        if tok != self.initial and tok != self._current and tok in self._states:
            self._fmu.free_state(self._states.pop(tok))

    def goto(self, token) -> None:
        """Put the FMU into ``token``'s state."""
        tok = int(round(float(token)))
        if tok == self._current:
            return
        if not self.spec.can_get_set_state:
            raise FmuError(f"{self.spec.path}: the FMU cannot get and set its state (canGetAndSetFMUState is false), "
                           "but the scheme steps it again from an earlier state; use a scheme that does not roll "
                           "back (zoh)")
        if tok not in self._states:
            raise RunError(f"{self.spec.path}: FMU state {tok} is no longer kept (a superseded pass of a step)")
        self._fmu.set_state(self._states[tok])
        self._current = tok

    def restart(self) -> int:
        """The token of the initial state: kept when the FMU can restore states, else a reset and a new token."""
        if self.spec.can_get_set_state:  # a new run from the kept initial state: the last run's states go
            for tok in [t for t in self._states if t != self.initial]:
                self._fmu.free_state(self._states.pop(tok))
            self._child.clear()
            self._energy = {t: e for t, e in self._energy.items() if t == self.initial}
            self._times = {self.initial: self._times[self.initial]}
            return self.initial
        if self._current == self.initial:  # not moved yet
            return self.initial
        self._fmu.restart()
        self._times.clear()
        self._energy.clear()
        self._child.clear()
        self.initial = self._new_token(0.0)
        return self.initial

    # -- the calls the master makes -------------------------------------------------
    def _set_inputs(self, K) -> None:
        sp = self.spec
        if sp.input_vrs:
            self._fmu.set(sp.input_vrs, [float(K[i]) for i in sp.input_index])

    def step(self, token, coefficients: np.ndarray, H: float) -> int:
        """One communication step of ``H`` from ``token`` with the input's Taylor ``coefficients``
        ((D + 1) × 24: value and time derivatives at the step's start); the new state's token."""
        sp = self.spec
        self.goto(token)
        t0 = self._times[self._current]
        self._set_inputs(coefficients[0])
        for order in range(1, sp.input_derivatives + 1):
            self._fmu.set_derivatives(order, [float(coefficients[order][i]) for i in sp.input_index])
        try:
            terminate = self._fmu.do_step(t0, float(H))
        except Exception as exc:
            raise RunError(f"{sp.path}: the FMU's step at t = {t0:g} s failed ({type(exc).__name__}: {exc})") from None
        if terminate:
            raise RunError(f"{sp.path}: the FMU asked to terminate at t = {t0 + H:g} s")
        start = self._current
        tok = self._new_token(t0 + float(H))
        if start in self._child:  # a redo of this step (a scheme's next pass): the earlier result is not read again
            self._forget(self._child[start])
        self._child[start] = tok
        return tok

    def wrench(self, token, K) -> np.ndarray:
        """The 6 wrench values in ``token``'s state with kinematics ``K`` (unmapped components zero)."""
        sp = self.spec
        self.goto(token)
        self._set_inputs(K)
        W = np.zeros(6)
        names = list(sp.output_vrs) + ([sp.energy_vr] if sp.energy_vr is not None else [])
        vals = self._fmu.get(names) if names else []
        W[list(sp.output_index)] = vals[:len(sp.output_vrs)]
        if sp.energy_vr is not None:  # kept for the energy balance: read at the records exchanged
            self._energy[self._current] = (np.asarray(K, float).tobytes(), float(vals[-1]))
        return W

    def dissipated(self, token) -> float:
        sp = self.spec
        if sp.dissipated_vr is None:
            return 0.0
        self.goto(token)
        return float(self._fmu.get([sp.dissipated_vr])[0])

    def energy(self, token, K) -> float | None:
        """The item's energy in ``token``'s state at kinematics ``K`` (J); needs an energy output.  ``None`` when
        that state is gone (an FMU that cannot restore states, read at other kinematics than it was stepped to)."""
        hit = self._energy.get(int(round(float(token))))
        if hit is not None and hit[0] == np.asarray(K, float).tobytes():
            return hit[1]
        if not self.spec.can_get_set_state and int(round(float(token))) != self._current:
            return None
        self.wrench(token, K)
        return self._energy[self._current][1]

    def feedthrough(self, token, K, acc_slice: slice) -> np.ndarray:
        """``D = ∂W/∂[a; alpha]`` (6 × 6) in ``token``'s state: directional derivatives, or central differences."""
        sp = self.spec
        self.goto(token)
        self._set_inputs(K)
        D = np.zeros((6, 6))
        rows = list(sp.output_index)
        for col, k in enumerate(range(acc_slice.start, acc_slice.stop)):
            if k not in sp.input_index or not rows:
                continue
            vr = sp.input_vrs[sp.input_index.index(k)]
            if sp.directional_derivatives:
                D[rows, col] = self._fmu.directional(list(sp.output_vrs), vr)
            else:
                h = 1e-6 * (1.0 + abs(float(K[k])))
                vals = []
                for du in (h, -h):
                    self._fmu.set([vr], [float(K[k]) + du])
                    vals.append(np.asarray(self._fmu.get(list(sp.output_vrs)), float))
                self._fmu.set([vr], [float(K[k])])
                D[rows, col] = (vals[0] - vals[1]) / (2 * h)
        return D



def _close(fmu, attrs) -> None:
    try:
        for s in attrs.get("_states", {}).values():
            fmu.free_state(s)
        attrs.get("_states", {}).clear()
        fmu.close()
    except Exception:  # a broken FMU at exit must not hide the error that brought us here
        pass


class _Fmi3:
    """FMI 3 calls through FMPy; input derivatives are the FMU's ``derivative`` input variables."""

    def __init__(self, spec, unzipdir, name):
        from fmpy.fmi3 import FMU3Slave

        md = spec.description
        self.spec = spec
        self.fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self._init()

    def _starts(self):
        if self.spec.start_values:
            vrs, values = zip(*self.spec.start_values)
            self.set(vrs, values)

    def _init(self):
        self._starts()
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def restart(self):
        self.fmu.reset()
        self._init()

    def set(self, vrs, values):
        self.fmu.setFloat64(list(vrs), list(values))

    def get(self, vrs):
        return self.fmu.getFloat64(list(vrs))

    def set_derivatives(self, order, values):
        self.fmu.setFloat64(list(self.spec.derivative_vrs[order - 1]), values)

    def do_step(self, t, h) -> bool:
        return bool(self.fmu.doStep(t, h, noSetFMUStatePriorToCurrentPoint=False)[1])

    def get_state(self):
        return self.fmu.getFMUState()

    def set_state(self, state):
        self.fmu.setFMUState(state)

    def free_state(self, state):
        self.fmu.freeFMUState(state)

    def directional(self, unknowns, known):
        return self.fmu.getDirectionalDerivative(unknowns, [known], [1.0])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


class _Fmi2(_Fmi3):
    """FMI 2 calls through FMPy; input derivatives through ``fmi2SetRealInputDerivatives``."""

    def __init__(self, spec, unzipdir, name):
        from fmpy.fmi2 import FMU2Slave

        md = spec.description
        self.spec = spec
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self._init()

    def _init(self):
        self._starts()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, vrs, values):
        self.fmu.setReal(list(vrs), list(values))

    def get(self, vrs):
        return self.fmu.getReal(list(vrs))

    def set_derivatives(self, order, values):
        self.fmu.setRealInputDerivatives(list(self.spec.input_vrs), [order] * len(values), values)

    def do_step(self, t, h) -> bool:
        self.fmu.doStep(t, h, noSetFMUStatePriorToCurrentPoint=False)
        return False

    def get_state(self):
        return self.fmu.getFMUstate()

    def set_state(self, state):
        self.fmu.setFMUstate(state)

    def free_state(self, state):
        self.fmu.freeFMUstate(state)

    def directional(self, unknowns, known):
        return self.fmu.getDirectionalDerivative(unknowns, [known], [1.0])
