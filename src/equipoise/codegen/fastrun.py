"""Whole fixed-step runs as one generated C loop.

CasADi generates C for the *step* ``step(x, u, h) -> x_next`` (one step,
never an unrolled loop); a dozen lines of C written here loop over it, so a
30,000-step run is one call from Python.  The input ``u`` and the step
length ``h`` are constant or given per step (a prescribed drive on a
non-uniform grid).  The loop stops at the first
non-finite state and reports where, so a blow-up is never returned as a
result.  Libraries are built and verified by :mod:`equipoise.codegen.cache`.

Without a compiler, :func:`make_run` returns the same run through CasADi's
``mapaccum`` (the VM): identical numbers, slower.  With ``background=True`` a
long step's library is built in a thread while the runs go on in the VM, and
they take the compiled loop once it is there.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from equipoise.codegen.background import BackgroundLibrary
from equipoise.codegen.cache import (find_compiler, generate_source, load_library_or_none, log_fallback,
                                     lookup_library)
from equipoise.codegen.split import split_source
from equipoise.integrate.steppers import NonFiniteStateError

_LOOP = r"""
/* ---- equipoise: fixed-step loop over the generated step ---- */
#include <stdlib.h>
#include <math.h>
#if defined(_WIN32)
#define EQP_EXPORT __declspec(dllexport)
#else
#define EQP_EXPORT __attribute__((visibility("default")))
#endif
#define EQP_NX @NX@
#define EQP_NY @NY@
EQP_EXPORT long long equipoise_run(const double* x0, const double* u, long long u_stride, const double* h,
                                   long long h_stride, long long n, double* X, double* Y) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, i, k;
  const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w;
  const casadi_real* x = x0;
  if (@STEP@_work(&sz_arg, &sz_res, &sz_iw, &sz_w)) return -1;
  arg = (const casadi_real**) malloc(sizeof(casadi_real*) * (sz_arg > 3 ? sz_arg : 3));
  res = (casadi_real**) malloc(sizeof(casadi_real*) * (sz_res > 2 ? sz_res : 2));
  iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  for (k = 0; k < n; ++k) {
    arg[0] = x; arg[1] = u + k * u_stride; arg[2] = h + k * h_stride;
    res[0] = X + k * EQP_NX;
#if EQP_NY > 0
    res[1] = Y + k * EQP_NY;  /* the outputs at the step's start */
#endif
    if (@STEP@(arg, res, iw, w, 0)) { k = -2 - k; break; }
    for (i = 0; i < EQP_NX; ++i) if (!isfinite(res[0][i])) break;
    if (i < EQP_NX) break;
    x = res[0];
  }
#if EQP_NY > 0
  if (k == n) {  /* the outputs at the final state: one more step with the last input, its state dropped */
    casadi_real* dropped = (casadi_real*) malloc(sizeof(casadi_real) * EQP_NX);
    arg[0] = x; arg[1] = u + (n - 1) * u_stride; arg[2] = h + (n - 1) * h_stride;
    res[0] = dropped; res[1] = Y + n * EQP_NY;
    if (@STEP@(arg, res, iw, w, 0)) k = -2 - n;
    free(dropped);
  }
#endif
  free(arg); free(res); free(iw); free(w);
  return k;
}
"""


@dataclass(frozen=True, eq=False)
class Run:
    """``run(x0, u, h, n) -> X`` (nx × n): ``n`` steps from ``x0``.

    ``u`` is constant (nu) or one column per step (nu × n); ``h`` is one step
    length or one per step (n).  ``X[:, k]`` is the state after step ``k``.

    A step with a second output, ``step(x, u, h) -> (x_next, y)`` where ``y``
    is evaluated at the step's start, makes the run return ``(X, Y)``: ``Y``
    (ny × (n + 1)) holds ``y`` at ``x0`` and at every state after it, the last
    one with the last step's input.  A run and its output columns are then
    one loop, sharing what the step's first stage computes.

    While its library is still being built (``make_run(..., background=True)``)
    a run goes on in the VM, in chunks that double, and takes the compiled loop
    for the rest as soon as it is there: the same numbers either way.
    ``last_vm_steps`` says how many steps the last call ran in the VM.
    """

    step: ca.Function
    compiled: bool
    _lib: object = None
    _state: dict = field(default_factory=dict)

    @property
    def nx(self) -> int:
        return self.step.size1_in(0)

    @property
    def nu(self) -> int:
        return self.step.size1_in(1)

    @property
    def ny(self) -> int:
        """Outputs per sample (0 for a step without them)."""
        return self.step.size1_out(1) if self.step.n_out() == 2 else 0

    @property
    def last_vm_steps(self) -> int:
        return self._state.get("vm_steps", 0)

    def _loop(self):
        """The generated loop's entry point, or ``None`` (VM only, or the library not built yet)."""
        if not self.compiled:
            return None
        lib = self._lib.get() if isinstance(self._lib, BackgroundLibrary) else self._lib
        return None if lib is None else _entry(lib)

    def __call__(self, x0, u, h, n: int, *, where: str = "fixed-step run", t0: float = 0.0,
                 out: np.ndarray | None = None):
        """The ``n`` states after ``x0``; a non-finite one raises :class:`NonFiniteStateError` at its time
        (``t0`` plus the steps taken).  ``out``: a Fortran-ordered (nx × n) float array to write them
        into (a view of a larger history, so that nothing is copied twice)."""
        n = int(n)
        if n < 1:
            raise ValueError(f"{where}: needs n >= 1 steps, got {n}")
        x0 = np.ascontiguousarray(np.asarray(x0, float).reshape(self.nx))
        u = np.asarray(u, float)
        per_step = u.ndim == 2 and u.shape[1] == n and n > 1
        if u.ndim == 2 and not per_step and u.shape[1] != 1:
            raise ValueError(f"{where}: u must be ({self.nu},) or ({self.nu}, {n}), got {u.shape}")
        U = np.asfortranarray(u.reshape(self.nu, n)) if per_step else np.ascontiguousarray(u.reshape(self.nu))
        H = np.ascontiguousarray(np.asarray(h, float).reshape(-1))
        if H.size not in (1, n):
            raise ValueError(f"{where}: h must be one step or {n}, got {H.size}")
        h_steps = H.size == n and n > 1
        if out is None:
            X = np.empty((self.nx, n), order="F")
        elif out.shape != (self.nx, n) or out.dtype != np.float64 or not out.flags.f_contiguous:
            raise ValueError(f"{where}: out must be a Fortran-ordered float array of shape {(self.nx, n)}")
        else:
            X = out
        ny = self.ny
        Y = np.empty((ny, n + 1), order="F") if ny else None

        def time_after(k: int) -> float:
            return float(t0 + (np.sum(H[:k + 1]) if h_steps else H[0] * (k + 1)))

        def seg(k: int, m: int):
            """Inputs, step lengths, states and outputs of steps ``k .. k + m - 1``."""
            return (U[:, k:k + m] if per_step else U, H[k:k + m] if h_steps else H, X[:, k:k + m],
                    Y[:, k:] if ny else None)

        k, x, chunk = 0, x0, 16
        self._state["vm_steps"] = 0
        while k < n:
            loop = self._loop()
            m = n - k if loop is not None or not isinstance(self._lib, BackgroundLibrary) else min(chunk, n - k)
            Us, Hs, Xs, Ys = seg(k, m)
            if loop is not None:
                done = loop(x, Us, self.nu if per_step else 0, Hs, 1 if h_steps else 0, m, Xs, Ys)
                if done < 0:
                    raise RuntimeError(f"{where}: generated step failed (code {done})")
                if done < m:
                    raise NonFiniteStateError(where, time_after(k + int(done)))
                return (X, Y) if ny else X
            res = self.step.mapaccum(m)(x, Us, Hs[None, :] if h_steps else Hs[0])
            Xs[...] = np.asarray(res[0] if ny else res, float).reshape(self.nx, m)
            bad = ~np.all(np.isfinite(Xs), axis=0)
            if bad.any():
                raise NonFiniteStateError(where, time_after(k + int(np.argmax(bad))))
            if ny:
                Ys[:, :m] = np.asarray(res[1], float).reshape(ny, m)
            self._state["vm_steps"] += m
            k, x, chunk = k + m, np.ascontiguousarray(Xs[:, -1]), 2 * chunk
        if ny:  # the outputs at the final state, with the last step's input
            Y[:, n] = np.asarray(self.step(x, U[:, -1] if per_step else U, H[-1])[1], float).reshape(ny)
        self._loop()  # a build that failed meanwhile is reported by this call, as it would have been before it
        return (X, Y) if ny else X


_PTR = ctypes.POINTER(ctypes.c_double)
# Below this much C (an 8-link chain's step: 74 kB, 0.4 s of gcc) a build is no wait worth hiding
BACKGROUND_MIN_SOURCE = 100_000


def _entry(lib):
    """``loop(x0, U, u_stride, H, h_stride, n, X, Y) -> steps done``: the C loop of ``lib`` on arrays."""
    fn = lib.equipoise_run
    if fn.restype is not ctypes.c_longlong:
        fn.argtypes = [_PTR, _PTR, ctypes.c_longlong, _PTR, ctypes.c_longlong, ctypes.c_longlong, _PTR, _PTR]
        fn.restype = ctypes.c_longlong

    def loop(x0, U, u_stride, H, h_stride, n, X, Y):
        return fn(x0.ctypes.data_as(_PTR), U.ctypes.data_as(_PTR), u_stride, H.ctypes.data_as(_PTR), h_stride, n,
                  X.ctypes.data_as(_PTR), Y.ctypes.data_as(_PTR) if Y is not None else None)
    return loop


# generated sources by step Function (kept with it, bounded): prebuild() and make_run() share one generation
_SOURCES: dict[int, tuple[ca.Function, str]] = {}


def run_source(step: ca.Function) -> tuple[str | tuple[str, str], str]:
    """``(C source, label)`` of the fixed-step loop over ``step`` (two units for a long step, see
    :mod:`equipoise.codegen.split`)."""
    hit = _SOURCES.get(id(step))
    if hit is None or hit[0] is not step:
        ny = step.size1_out(1) if step.n_out() == 2 else 0
        loop = _LOOP.replace("@STEP@", step.name()).replace("@NX@", str(step.size1_in(0))).replace("@NY@", str(ny))
        src = split_source(step, generate_source(step) + loop)
        if len(_SOURCES) >= 16:
            _SOURCES.pop(next(iter(_SOURCES)))
        hit = _SOURCES[id(step)] = (step, src)
    return hit[1], f"{step.name()}_loop"


def make_run(step: ca.Function, *, compile: bool | None = None, flags=None, background: bool = False) -> Run:
    """A :class:`Run` over ``step(x, u, h)``: a generated C loop when a compiler is present.

    ``background=True``: a library that is not in the cache yet and takes seconds to build (at least
    :data:`BACKGROUND_MIN_SOURCE` characters of C) is built in a thread, and the run goes on in the VM
    until it is there (:class:`~equipoise.codegen.background.BackgroundLibrary`); a shorter one is built
    at once, as without it.
    """
    if step.n_in() != 3 or step.n_out() not in (1, 2) or step.size1_in(2) != 1 or \
            step.size_out(0) != (step.size1_in(0), 1) or \
            (step.n_out() == 2 and not (step.size2_out(1) == 1 and step.sparsity_out(1).is_dense())):
        raise ValueError(f"step must be (x, u, h) -> x_next or (x_next, y), y a dense column; got {step}")
    cc = find_compiler() if compile is not False else None
    if cc is None:
        if compile is not False:  # asked for the VM: no warning
            log_fallback()
        return Run(step, False)
    src, label = run_source(step)
    long_build = sum(map(len, (src,) if isinstance(src, str) else src)) >= BACKGROUND_MIN_SOURCE
    if background and long_build and lookup_library_or_none(src, flags=flags, compiler=cc) is None:
        return Run(step, True, BackgroundLibrary(src, label=label, flags=flags, compiler=cc, loader=ctypes.CDLL))
    lib = load_library_or_none(src, ctypes.CDLL, label=label, flags=flags, compiler=cc)
    if lib is None:
        return Run(step, False)
    return Run(step, True, lib)


def lookup_library_or_none(source, *, flags, compiler):
    """The verified cached library of ``source`` or ``None``, also when the cache cannot be read (then the
    build says why)."""
    try:
        return lookup_library(source, flags=flags, compiler=compiler)
    except OSError:
        return None
