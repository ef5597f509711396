"""One evaluation from Python at the cost of the generated code: for users' own loops.

:class:`FastFunction` wraps a ``casadi.Function``: its generated C is loaded
from the verified cache (:mod:`equipoise.codegen.cache`) and called through
ctypes with every pointer (inputs, outputs, CasADi's work arrays) bound once,
when the object is made.  A call copies the inputs into preallocated buffers,
makes one foreign call without arguments to convert, and copies the outputs
out (or into ``out=``): no allocation, no CasADi dispatch.

:class:`Dynamics` offers the kernel's forward dynamics (ABA), inverse
dynamics (RNEA), mass matrix (CRBA) and site kinematics of a model or an
assembled system as such calls, each built on first use.

An object holds its own buffers: share one between threads only under a lock
(or make one per thread).  Without a compiler (``EQUIPOISE_COMPILE=0``, or
``compile=False``) the same calls go through CasADi's virtual machine, with
the same numbers.
"""

from __future__ import annotations

import ctypes
import functools

import casadi as ca
import numpy as np

from equipoise.codegen.cache import find_compiler, generate_source, load_library
from equipoise.codegen.fastmap import _dense
from equipoise.dynamics import kernel as K
from equipoise.dynamics.functions import function_name

_CALL = r"""
/* ---- equipoise: one evaluation with caller-owned buffers ---- */
#if defined(_WIN32)
#define EQP_EXPORT __declspec(dllexport)
#else
#define EQP_EXPORT __attribute__((visibility("default")))
#endif
/* one argument, {arg, res, iw, w}: ctypes converts one array faster than four pointers */
EQP_EXPORT int equipoise_call(void* const* ctx) {
  return @F@((const casadi_real**) ctx[0], (casadi_real**) ctx[1], (casadi_int*) ctx[2], (casadi_real*) ctx[3], 0);
}
"""


class FastFunction:
    """``ff(*inputs, out=None)``: ``f`` at one point, through its generated C with preallocated buffers.

    Inputs are array-likes of ``f.numel_in(i)`` numbers (column vectors,
    matrices flattened column-major).  Returns a new array per output (its
    shape ``f.size_out(j)``), or writes into ``out`` (one array, or a tuple
    for several outputs) and returns it.
    """

    def __init__(self, f: ca.Function, *, compile: bool | None = None, flags=None):
        if f.n_in() < 1 or f.n_out() < 1:
            raise ValueError(f"FastFunction needs a Function with inputs and outputs; got {f}")
        self.function = f
        # column vectors come back 1-D, matrices as matrices
        self._shapes = [(f.size1_out(j),) if f.size2_out(j) == 1 else tuple(f.size_out(j)) for j in range(f.n_out())]
        g = _dense(f)
        self._ins = [np.zeros(g.numel_in(i)) for i in range(g.n_in())]
        self._outs = [np.zeros(self._shapes[j], order="F") for j in range(g.n_out())]
        # flat views of the outputs: the C code writes column-major numbers there
        self._flat = [o.reshape(-1, order="F") for o in self._outs]
        cc = find_compiler() if compile is not False else None
        self.compiled = cc is not None
        self._call, self._vm = None, g
        if cc is not None:
            self._bind(g, cc, flags)
        self.call = _bound_call(self)

    def _bind(self, g: ca.Function, cc, flags) -> None:
        """Load the generated library and bind every pointer once."""
        name = g.name()
        lib = load_library(generate_source(g) + _CALL.replace("@F@", name), ctypes.CDLL, label=f"{name}_call",
                           flags=flags, compiler=cc)
        fn = lib.equipoise_call
        fn.argtypes = None  # the one argument is a ctypes array, passed as its address without conversion
        fn.restype = ctypes.c_int
        vp = ctypes.c_void_p
        self._arg = (vp * max(g.sz_arg(), g.n_in()))(*[b.ctypes.data for b in self._ins])
        self._res = (vp * max(g.sz_res(), g.n_out()))(*[o.ctypes.data for o in self._flat])
        self._iw = np.zeros(max(g.sz_iw(), 1), dtype=np.int64)  # casadi_int is long long in generated code
        self._w = np.zeros(max(g.sz_w(), 1))
        self._ctx = (vp * 4)(ctypes.addressof(self._arg), ctypes.addressof(self._res), self._iw.ctypes.data,
                             self._w.ctypes.data)
        self._call = functools.partial(fn, self._ctx)
        # the context holds bare addresses: the call keeps the buffers and the library alive itself, so that a
        # closure outliving this object never reads freed memory
        self._call.keep = (self._arg, self._res, self._iw, self._w, self._ins, self._outs, self._flat, lib)

        self.call = _bound_call(self)

    @property
    def n_in(self) -> int:
        return len(self._ins)

    def __call__(self, *inputs, out=None):
        return self.call(*inputs, out=out)

    def _evaluate(self) -> None:
        """``f`` on the input buffers into the output buffers."""
        if self._call is not None:
            if self._call():
                raise RuntimeError(f"generated {self.function.name()} failed")
            return
        res = self._vm(*self._ins)
        for flat, r in zip(self._flat, res if isinstance(res, (list, tuple)) else [res]):
            flat[:] = np.asarray(r, float).reshape(-1, order="F")


def _bound_call(ff: FastFunction):
    """The call as a plain closure over ``ff``'s buffers: a Python method call or ``*args`` loop would cost
    more than the generated code itself, so the usual arities get their own closures."""
    name, ins, outs = ff.function.name(), ff._ins, ff._outs
    ev = ff._call if ff._call is not None else None

    def run():
        if ev is None:
            ff._evaluate()
        elif ev():
            raise RuntimeError(f"generated {name} failed")

    if len(outs) == 1:
        o = outs[0]

        def give(out):
            if out is None:
                return o.copy()
            out[...] = o
            return out
    else:
        def give(out):
            if out is None:
                return tuple(b.copy() for b in outs)
            for dst, b in zip(out, outs):
                dst[...] = b
            return out

    if len(ins) == 1 and len(outs) == 1 and ev is not None:
        i0 = ins[0]

        def call1(x, out=None):
            i0[:] = x
            if ev():
                raise RuntimeError(f"generated {name} failed")
            if out is None:
                return o.copy()
            out[...] = o
            return out
        return call1
    if len(ins) == 3 and len(outs) == 1 and ev is not None:
        i0, i1, i2 = ins

        def call3(x, y, z, out=None):
            i0[:] = x
            i1[:] = y
            i2[:] = z
            if ev():
                raise RuntimeError(f"generated {name} failed")
            if out is None:
                return o.copy()
            out[...] = o
            return out
        return call3

    def call(*inputs, out=None):
        if len(inputs) != len(ins):
            raise TypeError(f"{name} takes {len(ins)} inputs, got {len(inputs)}")
        for buf, x in zip(ins, inputs):
            buf[:] = x  # one copy, no allocation; a wrong size raises here
        run()
        return give(out)
    return call


class Dynamics:
    """The kernel's algorithms of a model (or of an assembled system's whole tree) as fast single calls.

    ``dyn.fd(q, v, tau, out=None)`` (ABA), ``dyn.rnea(q, v, a, out=None)``,
    ``dyn.M(q, out=None)`` (CRBA, nv × nv) and ``dyn.site(name)(q, v, a,
    out=None)`` (the site's kinematics record, :data:`~equipoise.dynamics.records.KIN_SIZE`
    numbers) are plain functions over preallocated buffers
    (:class:`FastFunction`), each generated and compiled on first use.
    Joint springs and dampers, gravity and external loads are the model's.
    """

    def __init__(self, model, *, compile: bool | None = None, flags=None):
        self.model = getattr(model, "model", model)  # a System's assembled tree, or a Model
        self._compile, self._flags, self._sites = compile, flags, {}

    def __getattr__(self, name):  # fd, rnea, M: built on first access, then plain attributes
        build = {"fd": self._fd, "rnea": self._rnea, "M": self._mass}.get(name)
        if build is None:
            raise AttributeError(name)
        call = FastFunction(build(), compile=self._compile, flags=self._flags).call
        setattr(self, name, call)
        return call

    def _syms(self):
        n = self.model.nv
        return tuple(ca.SX.sym(s, n) for s in ("q", "v", "u"))

    def _fd(self):
        q, v, tau = self._syms()
        return ca.Function(function_name(self.model.name, "fd"), [q, v, tau],
                           [K.forward_dynamics(self.model, q, v, tau)], ["q", "v", "tau"], ["a"])

    def _rnea(self):
        q, v, a = self._syms()
        return ca.Function(function_name(self.model.name, "rnea"), [q, v, a],
                           [K.inverse_dynamics(self.model, q, v, a)], ["q", "v", "a"], ["tau"])

    def _mass(self):
        q, _, _ = self._syms()
        return ca.Function(function_name(self.model.name, "M"), [q], [ca.densify(K.crba(self.model, q))],
                           ["q"], ["M"])

    def site(self, name: str):
        """``(q, v, a, out=None) -> kin``: site ``name``'s kinematics record (see :mod:`equipoise.dynamics.records`)."""
        if name not in self._sites:
            if name not in {s.name for s in self.model.sites}:
                raise KeyError(f"model '{self.model.name}' has no site '{name}'")
            q, v, a = self._syms()
            f = ca.Function(function_name(self.model.name, "kin", name), [q, v, a],
                            [K.site_kinematics(self.model, name, q, v, a).to_vector()], ["q", "v", "a"], ["kin"])
            self._sites[name] = FastFunction(f, compile=self._compile, flags=self._flags).call
        return self._sites[name]
