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

from equipoise.codegen.cache import find_compiler, generate_source, load_library_or_none, log_fallback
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

    @property
    def ny(self) -> int:
        """Outputs per sample (0 for a step without them)."""
        return self.step.size1_out(1) if self.step.n_out() == 2 else 0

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

        def time_after(k: int) -> float:
            return float(t0 + (np.sum(H[:k + 1]) if h_steps else H[0] * (k + 1)))

        ny = self.ny
        if not self.compiled:
            res = self.step.mapaccum(n)(x0, U, H[None, :] if h_steps else H[0])
            X = np.asarray(res[0] if ny else res, float).reshape(self.nx, n)
            bad = ~np.all(np.isfinite(X), axis=0)
            if bad.any():
                raise NonFiniteStateError(where, time_after(int(np.argmax(bad))))
            if out is not None:
                out[...] = X
                X = out
            if not ny:
                return X
            y_end = self.step(X[:, -1], U[:, -1] if per_step else U, H[-1])[1]
            return X, np.column_stack([np.asarray(res[1], float).reshape(ny, n), np.asarray(y_end, float)])
        if out is None:
            X = np.empty((self.nx, n), order="F")
        elif out.shape != (self.nx, n) or out.dtype != np.float64 or not out.flags.f_contiguous:
            raise ValueError(f"{where}: out must be a Fortran-ordered float array of shape {(self.nx, n)}")
        else:
            X = out
        ptr = ctypes.POINTER(ctypes.c_double)
        Y = np.empty((ny, n + 1), order="F") if ny else None
        done = self._lib.equipoise_run(x0.ctypes.data_as(ptr), U.ctypes.data_as(ptr), self.nu if per_step else 0,
                                       H.ctypes.data_as(ptr), 1 if h_steps else 0, n, X.ctypes.data_as(ptr),
                                       Y.ctypes.data_as(ptr) if ny else None)
        if done < 0:
            raise RuntimeError(f"{where}: generated step failed (code {done})")
        if done < n:
            raise NonFiniteStateError(where, time_after(int(done)))
        return (X, Y) if ny else X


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


def make_run(step: ca.Function, *, compile: bool | None = None, flags=None) -> Run:
    """A :class:`Run` over ``step(x, u, h)``: a generated C loop when a compiler is present."""
    if step.n_in() != 3 or step.n_out() not in (1, 2) or step.size1_in(2) != 1 or \
            step.size_out(0) != (step.size1_in(0), 1) or (step.n_out() == 2 and not (step.size2_out(1) == 1 and step.sparsity_out(1).is_dense())):
        raise ValueError(f"step must be (x, u, h) -> x_next or (x_next, y), y a dense column; got {step}")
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
    fn.argtypes = [ptr, ptr, ctypes.c_longlong, ptr, ctypes.c_longlong, ctypes.c_longlong, ptr, ptr]
    fn.restype = ctypes.c_longlong
    return Run(step, True, lib)
