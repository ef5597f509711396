"""The one error hierarchy of equipoise: every exception it raises on purpose derives from :class:`EquipoiseError`.

Two families, which the command line maps to two exit codes:

* **the input is wrong** (:class:`InputError` and its subclasses, also ``ValueError``): a model, a
  scenario or problem file, an argument, a motion file.  The CLI prints one line and exits 2;
* **a valid run failed** (:class:`RunError` and its subclasses, also ``RuntimeError``): an integrator
  that cannot go on, a coupling that diverges, a solver that fails, a compiler or cache that cannot be
  used.  The CLI prints one line and exits 1.

Messages describe the Python call; they never name CLI flags (the CLI adds its own hint).
docs/architecture.md tables every class.  This module imports nothing of equipoise, so every layer
can raise from it.
"""

from __future__ import annotations


class EquipoiseError(Exception):
    """Base class of every error equipoise raises on purpose."""

    def __reduce__(self):
        # picklable whatever the subclass's __init__ takes (an error raised in a worker process reaches the
        # caller as itself): rebuilt without __init__, from its message and attributes
        return (_restored, (type(self), self.args), self.__dict__)


def _restored(cls, args):
    err = cls.__new__(cls)
    err.args = args
    return err


# --- the input is wrong ---------------------------------------------------------------------------------

class InputError(EquipoiseError, ValueError):
    """An argument or an input file is invalid; the message says which and why."""


class InvalidModelError(InputError):
    """A model or scenario description is invalid.  ``problems`` lists every problem found."""

    def __init__(self, problems: list[str], source: str | None = None):
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        n = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{head}{n} problem{'s' if n != 1 else ''} in model description:\n{lines}")


class InvalidProblemError(InvalidModelError):
    """A prediction problem (or its file) is invalid; ``problems`` lists every problem found."""

    def __init__(self, problems: list[str], source: str | None = None):
        super().__init__(problems, source)
        head = f"{source}: " if source else ""
        n = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        self.args = (f"{head}{n} problem{'s' if n != 1 else ''} in prediction problem:\n{lines}",)


class ModelImportError(InputError):
    """A URDF or MJCF file holds something an equipoise tree cannot represent; the message names the elements."""
class EquilibriumError(InputError):
    """No stable static equilibrium of the equipment exists (or was found) in the body's given pose.

    ``items`` names the items that could not be balanced; the message says what to state instead.
    """

    def __init__(self, items, reason: str):
        self.items = list(items)
        self.reason = reason
        super().__init__(f"static equilibrium of {', '.join(repr(i) for i in self.items)}: {reason}; state the "
                         f"initial state of {'this item' if len(self.items) == 1 else 'these items'} explicitly "
                         "(equipment_initial: item -> its q and v) instead of 'equilibrium'")


class UnsupportedEquipmentError(InputError):
    """The requested solver does not support this item of equipment."""


class FmuError(InputError):
    """An FMU cannot serve as equipment as asked: its file, its modelDescription, its variable mapping, or a
    capability the chosen co-simulation scheme needs (saving and restoring its state); the message says which."""


class ResultFileError(InputError):
    """A result or motion file cannot be read; the message says where (``file:line``) and why."""


class StorageFormatError(ResultFileError):
    """A file is not a well-formed OpenSim storage file; the message says where (``file:line``)."""


class MotionFileError(ResultFileError):
    """A motion file cannot be read; the message says where and why."""


# --- a valid run failed ---------------------------------------------------------------------------------

class IncompatibleRunsError(InputError):
    """Two runs cannot be shown together as asked (their bodies in one 3D view); the message says why."""


class RunError(EquipoiseError, RuntimeError):
    """A run with valid inputs could not be completed."""


class NonFiniteStateError(RunError, FloatingPointError):
    """A state became NaN or infinite."""

    def __init__(self, where: str, t: float):
        self.where, self.t = where, t
        super().__init__(f"{where}: non-finite state at t = {t:.6g} s; reduce the step or check the model")


class IntegrationError(RunError):
    """The adaptive reference integrator could not complete the run."""


class CouplingError(RunError):
    """Body and equipment could not be coupled: a co-simulation or a staggered prediction failed.

    A co-simulation failure (:meth:`at_macro_step`) sets ``scheme``, ``macro_step``, ``t``,
    ``cause`` and ``suggestion``; a staggered prediction sets ``residuals`` (the history of
    ``max|W̃ − W|``, N and N·m) and ``omegas`` (its relaxation factors).  The others stay
    ``None`` or empty.
    """

    kind = "failed"

    def __init__(self, message: str, *, scheme: str | None = None, macro_step: int | None = None,
                 t: float | None = None, cause: str | None = None, suggestion: str | None = None,
                 residuals=(), omegas=()):
        self.scheme, self.macro_step, self.t = scheme, macro_step, t
        self.cause, self.suggestion = cause, suggestion
        self.residuals = [float(r) for r in residuals]
        self.omegas = [float(w) for w in omegas]
        super().__init__(message)

    @classmethod
    def at_macro_step(cls, scheme: str, macro_step: int, t: float, cause: str, suggestion: str) -> "CouplingError":
        """A co-simulation failure at one macro step, with its likely cause and a suggestion."""
        return cls(f"co-simulation ({scheme}) {cls.kind} at macro step {int(macro_step)} (t = {float(t):.6g} s): "
                   f"{cause}. Suggestion: {suggestion}", scheme=scheme, macro_step=int(macro_step), t=float(t),
                   cause=cause, suggestion=suggestion)


class CouplingDivergedError(CouplingError):
    """The coupled iterates ran away: non-finite states, or an energy or residual blow-up."""

    kind = "diverged"


class CouplingNotConvergedError(CouplingError):
    """An iteration (an iterative co-simulation scheme, a staggered prediction) missed its tolerance."""

    kind = "did not converge"


class CouplingStalledError(CouplingNotConvergedError):
    """The staggered prediction's iteration stopped making progress, or ran out of iterations."""


class PredictionError(RunError):
    """A prediction could not be solved."""


class SolverFailedError(PredictionError):
    """The NLP solver (IPOPT, or FATROP when chosen) did not solve the NLP: ``return_status`` and ``stats`` say
    how it ended."""

    def __init__(self, return_status: str, stats: dict, *, where: str = "NLP", solver: str = "IPOPT"):
        self.return_status = str(return_status)
        self.stats = dict(stats)
        self.solver, self.where = str(solver), str(where)
        it = stats.get("iter_count", "?")
        super().__init__(f"{where}: {self.solver} ended with '{self.return_status}' after {it} iterations")



class SensitivityError(PredictionError):
    """The sensitivities of an optimum cannot be computed: its KKT matrix on the active set is singular
    (the active constraints are not independent, or the optimum is not a strict local minimum)."""


class UnsupportedSolverError(InputError):
    """The chosen NLP solver cannot take this problem (FATROP needs a stage form: Hermite–Simpson)."""


class CompilationError(RunError):
    """The C compiler failed on generated code (or cannot be run)."""


class CacheSecurityError(RunError):
    """The kernel cache is not private to this user (or was tampered with), so nothing is loaded from it."""


class PeerUnavailableError(EquipoiseError, ImportError):
    """An optional peer library (Pinocchio, MuJoCo, OpenSim, ...) is not installed; the message says what to install."""


class TooLargeError(InputError):
    """A run was asked for that needs more memory than the machine has; ``needed_bytes`` and ``available_bytes``."""

    def __init__(self, message: str, *, needed_bytes: float, available_bytes: float):
        self.needed_bytes, self.available_bytes = float(needed_bytes), float(available_bytes)
        super().__init__(message)
