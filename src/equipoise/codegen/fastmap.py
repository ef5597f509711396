"""Column-wise evaluation of a Function over many inputs as one generated C loop.

The companion of :mod:`equipoise.codegen.fastrun` for evaluations that do not chain:
``make_map(f)(A, B, ...)`` evaluates ``f`` on every column of its input
arrays (input ``i`` is ``size_in(i)`` × n, output ``j`` is ``size_out(j)`` ×
n).  CasADi generates C for ``f`` alone (one evaluation); a dozen lines of C
appended here loop over the columns, so ``n`` evaluations are one call from
Python and cost what the generated code costs.  Libraries are built and
verified by :mod:`equipoise.codegen.cache`.

Without a compiler (or with ``compile=False``) the same evaluation goes
through ``f.map(n)`` in CasADi's VM: identical numbers, slower.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.codegen.cache import find_compiler, generate_source, load_library_or_none, log_fallback

_LOOP = r"""
/* ---- equipoise: column-wise loop over the generated function ---- */
#include <stdlib.h>
#if defined(_WIN32)
#define EQP_EXPORT __declspec(dllexport)
#else
#define EQP_EXPORT __attribute__((visibility("default")))
#endif
static const casadi_int eqp_in_nnz[@NIN@] = {@IN_NNZ@};
static const casadi_int eqp_out_nnz[@NOUT@] = {@OUT_NNZ@};
EQP_EXPORT long long equipoise_map(const double* const* in, double* const* out, long long n) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
  long long k, status = n;
  const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w;
  if (@F@_work(&sz_arg, &sz_res, &sz_iw, &sz_w)) return -1;
  arg = (const casadi_real**) malloc(sizeof(casadi_real*) * (sz_arg > @NIN@ ? sz_arg : @NIN@));
  res = (casadi_real**) malloc(sizeof(casadi_real*) * (sz_res > @NOUT@ ? sz_res : @NOUT@));
  iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  for (k = 0; k < n; ++k) {
    for (i = 0; i < @NIN@; ++i) arg[i] = in[i] + k * eqp_in_nnz[i];
    for (i = 0; i < @NOUT@; ++i) res[i] = out[i] + k * eqp_out_nnz[i];
    if (@F@(arg, res, iw, w, 0)) { status = -2 - k; break; }
  }
  free(arg); free(res); free(iw); free(w);
  return status;
}
"""


def _dense(f: ca.Function) -> ca.Function:
    """``f`` with dense column-vector inputs and outputs (a wrapper only when some are not)."""
    if all(f.sparsity_in(i).is_dense() and f.size2_in(i) == 1 for i in range(f.n_in())) and \
            all(f.sparsity_out(j).is_dense() and f.size2_out(j) == 1 for j in range(f.n_out())):
        return f
    ins = [ca.MX.sym(f.name_in(i), f.numel_in(i)) for i in range(f.n_in())]
    args = [ca.reshape(x, f.size1_in(i), f.size2_in(i)) for i, x in enumerate(ins)]
    outs = [ca.vec(ca.densify(o)) for o in f.call(args)]
    return ca.Function(f"{f.name()}_dense", ins, outs, f.name_in(), f.name_out())


def _columns(a, rows: int) -> np.ndarray:
    """``a`` as ``rows`` × n; an empty input (``rows = 0``) keeps its own column count (0 × n)."""
    a = np.asarray(a, float)
    if rows == 0:
        return a.reshape(0, a.shape[1] if a.ndim == 2 else 0)
    return a.reshape(rows, -1)


@dataclass(frozen=True, eq=False)
class Map:
    """``m(*inputs) -> [outputs]``: ``f`` on every column (input ``i`` is ``numel_in(i)`` × n)."""

    f: ca.Function
    compiled: bool
    _lib: object = None

    def __call__(self, *inputs) -> list[np.ndarray]:
        f = self.f
        if len(inputs) != f.n_in():
            raise ValueError(f"{f.name()} takes {f.n_in()} inputs, got {len(inputs)}")
        cols = [np.asfortranarray(_columns(a, f.numel_in(i))) for i, a in enumerate(inputs)]
        n = cols[0].shape[1] if cols else 0
        if any(c.shape[1] != n for c in cols):
            raise ValueError(f"{f.name()}: every input needs the same number of columns; got "
                             f"{[c.shape[1] for c in cols]}")
        if not self.compiled:
            res = f.map(n)(*cols)
            res = res if isinstance(res, (list, tuple)) else [res]
            return [np.asarray(r, float).reshape(f.numel_out(j), n) for j, r in enumerate(res)]
        outs = [np.empty((f.numel_out(j), n), order="F") for j in range(f.n_out())]
        dptr = ctypes.POINTER(ctypes.c_double)
        ins_c = (dptr * len(cols))(*[c.ctypes.data_as(dptr) for c in cols])
        outs_c = (dptr * len(outs))(*[o.ctypes.data_as(dptr) for o in outs])
        done = self._lib.equipoise_map(ins_c, outs_c, n)
        if done != n:
            raise RuntimeError(f"generated {f.name()} failed at column {-2 - done} (code {done})")
        return outs


# generated sources by Function (kept with it, bounded): prebuild() and make_map() share one generation
_SOURCES: dict[int, tuple[ca.Function, ca.Function, str]] = {}


def map_source(f: ca.Function) -> tuple[ca.Function, str, str]:
    """``(dense f, C source, label)`` of the column loop over ``f``."""
    hit = _SOURCES.get(id(f))
    if hit is None or hit[0] is not f:
        g = _dense(f)
        name = g.name()
        loop = (_LOOP.replace("@F@", name).replace("@NIN@", str(g.n_in())).replace("@NOUT@", str(g.n_out()))
                .replace("@IN_NNZ@", ", ".join(str(g.numel_in(i)) for i in range(g.n_in())))
                .replace("@OUT_NNZ@", ", ".join(str(g.numel_out(j)) for j in range(g.n_out()))))
        if len(_SOURCES) >= 16:
            _SOURCES.pop(next(iter(_SOURCES)))
        hit = _SOURCES[id(f)] = (f, g, generate_source(g) + loop)
    return hit[1], hit[2], f"{hit[1].name()}_map"


def make_map(f: ca.Function, *, compile: bool | None = None, flags=None) -> Map:
    """A :class:`Map` over ``f``: a generated C loop when a compiler is present."""
    if f.n_in() < 1 or f.n_out() < 1:
        raise ValueError(f"make_map needs a Function with inputs and outputs; got {f}")
    cc = find_compiler() if compile is not False else None
    if cc is None:
        if compile is not False:  # asked for the VM: no warning
            log_fallback()
        return Map(_dense(f), False)
    g, src, label = map_source(f)
    lib = load_library_or_none(src, ctypes.CDLL, label=label, flags=flags, compiler=cc)
    if lib is None:
        return Map(g, False)
    fn = lib.equipoise_map
    dptr = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.POINTER(dptr), ctypes.POINTER(dptr), ctypes.c_longlong]
    fn.restype = ctypes.c_longlong
    return Map(g, True, lib)
