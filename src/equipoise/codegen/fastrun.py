"""Whole fixed-step runs as one generated C loop.

CasADi generates C for the *step* ``step(x, u, h) -> x_next`` (one step,
never an unrolled loop); a dozen lines of C written here loop over it, so a
30,000-step run is one call from Python.  The input ``u`` and the step
length ``h`` are constant or given per step (a prescribed drive on a
non-uniform grid).  The loop stops at the first
non-finite state and reports where, so a blow-up is never returned as a
result.  Libraries are built and verified by :mod:`equipoise.codegen.cache`.

Without a compiler, :func:`make_run` returns the same run through CasADi's
``mapaccum`` (the VM): identical numbers, slower.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.codegen.cache import DEFAULT_FLAGS, find_compiler, generate_source, load_library_or_none, log_fallback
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
EQP_EXPORT long long equipoise_run(const double* x0, const double* u, long long u_stride, const double* h,
                                   long long h_stride, long long n, double* X) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, i, k;
  const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w;
  const casadi_real* x = x0;
  if (@STEP@_work(&sz_arg, &sz_res, &sz_iw, &sz_w)) return -1;
  arg = (const casadi_real**) malloc(sizeof(casadi_real*) * (sz_arg > 3 ? sz_arg : 3));
  res = (casadi_real**) malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  for (k = 0; k < n; ++k) {
    arg[0] = x; arg[1] = u + k * u_stride; arg[2] = h + k * h_stride;
    res[0] = X + k * @NX@;
    if (@STEP@(arg, res, iw, w, 0)) { k = -2 - k; break; }
    for (i = 0; i < @NX@; ++i) if (!isfinite(res[0][i])) break;
    if (i < @NX@) break;
    x = res[0];
  }
  free(arg); free(res); free(iw); free(w);
  return k;
}
"""


@dataclass(frozen=True, eq=False)
class Run:
    """``run(x0, u, h, n) -> X`` (nx × n): ``n`` steps from ``x0``.

    ``u`` is constant (nu) or one column per step (nu × n); ``h`` is one step
    length or one per step (n).  ``X[:, k]`` is the state after step ``k``.
    """

    step: ca.Function
    compiled: bool
    _lib: object = None

    @property
    def nx(self) -> int:
        return self.step.size1_in(0)

    @property
    def nu(self) -> int:
        return self.step.size1_in(1)

    def __call__(self, x0, u, h, n: int, *, where: str = "fixed-step run", t0: float = 0.0,
                 out: np.ndarray | None = None) -> np.ndarray:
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

        def time_after(k: int) -> float:
            return float(t0 + (np.sum(H[:k + 1]) if h_steps else H[0] * (k + 1)))

        if not self.compiled:
            X = np.asarray(self.step.mapaccum(n)(x0, U, H[None, :] if h_steps else H[0]), float).reshape(self.nx, n)
            bad = ~np.all(np.isfinite(X), axis=0)
            if bad.any():
                raise NonFiniteStateError(where, time_after(int(np.argmax(bad))))
            if out is not None:
                out[...] = X
                return out
            return X
        if out is None:
            X = np.empty((self.nx, n), order="F")
        elif out.shape != (self.nx, n) or out.dtype != np.float64 or not out.flags.f_contiguous:
            raise ValueError(f"{where}: out must be a Fortran-ordered float array of shape {(self.nx, n)}")
        else:
            X = out
        ptr = ctypes.POINTER(ctypes.c_double)
        done = self._lib.equipoise_run(x0.ctypes.data_as(ptr), U.ctypes.data_as(ptr), self.nu if per_step else 0,
                                       H.ctypes.data_as(ptr), 1 if h_steps else 0, n, X.ctypes.data_as(ptr))
        if done < 0:
            raise RuntimeError(f"{where}: generated step failed (code {done})")
        if done < n:
            raise NonFiniteStateError(where, time_after(int(done)))
        return X


# generated sources by step Function (kept with it, bounded): prebuild() and make_run() share one generation
_SOURCES: dict[int, tuple[ca.Function, str]] = {}


def run_source(step: ca.Function) -> tuple[str, str]:
    """``(C source, label)`` of the fixed-step loop over ``step``."""
    hit = _SOURCES.get(id(step))
    if hit is None or hit[0] is not step:
        src = generate_source(step) + _LOOP.replace("@STEP@", step.name()).replace("@NX@", str(step.size1_in(0)))
        if len(_SOURCES) >= 16:
            _SOURCES.pop(next(iter(_SOURCES)))
        hit = _SOURCES[id(step)] = (step, src)
    return hit[1], f"{step.name()}_loop"


def make_run(step: ca.Function, *, compile: bool | None = None, flags=DEFAULT_FLAGS) -> Run:
    """A :class:`Run` over ``step(x, u, h)``: a generated C loop when a compiler is present."""
    if step.n_in() != 3 or step.n_out() != 1 or step.size1_in(2) != 1:
        raise ValueError(f"step must be (x, u, h) -> x_next; got {step}")
    cc = find_compiler() if compile is not False else None
    if cc is None:
        if compile is not False:  # asked for the VM: no warning
            log_fallback()
        return Run(step, False)
    src, label = run_source(step)
    lib = load_library_or_none(src, ctypes.CDLL, label=label, flags=flags, compiler=cc)
    if lib is None:
        return Run(step, False)
    fn = lib.equipoise_run
    ptr = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ptr, ptr, ctypes.c_longlong, ptr, ctypes.c_longlong, ctypes.c_longlong, ptr]
    fn.restype = ctypes.c_longlong
    return Run(step, True, lib)
