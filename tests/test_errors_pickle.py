"""Every error class survives a pickle round trip (errors raised in worker processes reach the caller)."""

import inspect
import pickle

import pytest

import equipoise.errors as E

SAMPLES = {
    E.InvalidModelError: (["a", "b"], "m.yaml"), E.InvalidProblemError: (["x"], "p.yaml"),
    E.EquilibriumError: (["smd"], "no spring"), E.NonFiniteStateError: ("integrate", 0.5),
    E.SolverFailedError: ("Maximum_Iterations_Exceeded", {"iter_count": 3}),
    E.TooLargeError: ("too big", ), E.CouplingError: ("diverged",),
}
KWARGS = {E.TooLargeError: {"needed_bytes": 2e9, "available_bytes": 1e9}}


def _instance(cls):
    for base in cls.__mro__:
        if base in SAMPLES:
            return cls(*SAMPLES[base], **KWARGS.get(base, {}))
    return cls("a message")


@pytest.mark.parametrize("cls", [c for _, c in inspect.getmembers(E, inspect.isclass)
                                 if issubclass(c, E.EquipoiseError)], ids=lambda c: c.__name__)
def test_round_trip_keeps_type_message_and_attributes(cls):
    err = _instance(cls)
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is cls and str(back) == str(err) and back.__dict__ == err.__dict__
