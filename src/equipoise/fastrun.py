"""Whole fixed-step runs as one generated C loop.

CasADi generates C for the *step* ``step(x, u, h) -> x_next`` (one step,
never an unrolled loop); a dozen lines of C written here loop over it, so a
30,000-step run is one call from Python.  The loop stops at the first
non-finite state and reports where, so a blow-up is never returned as a
result.  Libraries are built and verified by :mod:`equipoise.codegen`.

Without a compiler, :func:`make_run` returns the same run through CasADi's
``mapaccum`` (the VM): identical numbers, slower.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .codegen import DEFAULT_FLAGS, find_compiler, generate_source, load_library
from .integrate.steppers import NonFiniteStateError

_LOOP = r"""
/* ---- equipoise: fixed-step loop over the generated step ---- */
#include <stdlib.h>
#include <math.h>
#if defined(_WIN32)
#define EQP_EXPORT __declspec(dllexport)
#else
#define EQP_EXPORT __attribute__((visibility("default")))
#endif
EQP_EXPORT long long equipoise_run(const double* x0, const double* u, long long u_stride, double h,
                                   long long n, double* X) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, i, k;
  const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w;
  const casadi_real* x = x0;
  if (@STEP@_work(&sz_arg, &sz_res, &sz_iw, &sz_w)) return -1;
  arg = (const casadi_real**) malloc(sizeof(casadi_real*) * (sz_arg > 3 ? sz_arg : 3));
  res = (casadi_real**) malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  for (k = 0; k < n; ++k) {
    arg[0] = x; arg[1] = u + k * u_stride; arg[2] = &h;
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
    """``run(x0, u, h, n) -> X`` (nx × n): ``n`` steps from ``x0``; ``u`` constant (nu) or per step (nu × n)."""

    step: ca.Function
    compiled: bool
    _lib: object = None

    @property
    def nx(self) -> int:
        return self.step.size1_in(0)

    @property
    def nu(self) -> int:
        return self.step.size1_in(1)

    def __call__(self, x0, u, h: float, n: int, *, where: str = "fixed-step run") -> np.ndarray:
        x0 = np.ascontiguousarray(np.asarray(x0, float).reshape(self.nx))
        u = np.asarray(u, float)
        per_step = u.ndim == 2 and u.shape[1] == n and n > 1
        if per_step:
            U = np.asfortranarray(u.reshape(self.nu, n))
        else:
            U = np.ascontiguousarray(u.reshape(self.nu))
        if not self.compiled:
            X = np.asarray(self.step.mapaccum(n)(x0, U if per_step else U, h), float).reshape(self.nx, n)
            bad = ~np.all(np.isfinite(X), axis=0)
            if bad.any():
                raise NonFiniteStateError(where, float(h * (np.argmax(bad) + 1)))
            return X
        X = np.empty((self.nx, n), order="F")
        stride = self.nu if per_step else 0
        ptr = ctypes.POINTER(ctypes.c_double)
        done = self._lib.equipoise_run(x0.ctypes.data_as(ptr), U.ctypes.data_as(ptr), stride, float(h), int(n),
                                       X.ctypes.data_as(ptr))
        if done < 0:
            raise RuntimeError(f"{where}: generated step failed (code {done})")
        if done < n:
            raise NonFiniteStateError(where, float(h * (done + 1)))
        return X


def make_run(step: ca.Function, *, compile: bool | None = None, flags=DEFAULT_FLAGS) -> Run:
    """A :class:`Run` over ``step(x, u, h)``: a generated C loop when a compiler is present."""
    if step.n_in() != 3 or step.n_out() != 1 or step.size1_in(2) != 1:
        raise ValueError(f"step must be (x, u, h) -> x_next; got {step}")
    cc = find_compiler() if compile is not False else None
    if cc is None:
        return Run(step, False)
    name = step.name()
    src = generate_source(step) + _LOOP.replace("@STEP@", name).replace("@NX@", str(step.size1_in(0)))
    lib = load_library(src, ctypes.CDLL, label=f"{name}_loop", flags=flags, compiler=cc)
    fn = lib.equipoise_run
    ptr = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ptr, ptr, ctypes.c_longlong, ctypes.c_double, ctypes.c_longlong, ptr]
    fn.restype = ctypes.c_longlong
    return Run(step, True, lib)
