"""The fast single call (equipoise.codegen.fast): same numbers as the VM, and as Pinocchio (independent).

* ``FastFunction`` against CasADi's own evaluation (1e-12), for one, two and
  three inputs, several outputs and a matrix output; ``out=`` is written in
  place and returned.
* ``Dynamics.fd/rnea/M`` of an 8-link chain against ``pinocchio.aba/rnea/crba``
  (1e-10 relative), the buffers surviving their ``Dynamics`` object.
"""

import gc

import casadi as ca
import numpy as np
import pytest

from equipoise.codegen.cache import find_compiler
from equipoise.codegen.fast import Dynamics, FastFunction
from equipoise.model.builders import planar_chain

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler on this machine")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(tmp_path / "kernels"))


def _functions():
    x, y, z = ca.SX.sym("x", 3), ca.SX.sym("y", 2), ca.SX.sym("z", 1)
    return [ca.Function("one", [x], [ca.sin(x) * ca.sum1(x)]),
            ca.Function("two", [x, y], [ca.vertcat(x * y[0], y), ca.mtimes(x, y.T)]),
            ca.Function("three", [x, y, z], [ca.dot(x, x) * z + y[1]])]


@pytest.mark.parametrize("compile", [None, False])
def test_matches_casadi(cache, compile):
    if compile is None and find_compiler() is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(3)
    for f in _functions():
        ff = FastFunction(f, compile=compile)
        args = [rng.normal(size=f.numel_in(i)) for i in range(f.n_in())]
        ref = f(*args)
        ref = [np.asarray(r, float) for r in (ref if isinstance(ref, (list, tuple)) else [ref])]
        got = ff(*args)
        got = list(got) if isinstance(got, tuple) else [got]
        for g, r in zip(got, ref):
            np.testing.assert_allclose(g.reshape(r.shape), r, rtol=1e-12, atol=1e-14)
        outs = tuple(np.empty_like(g) for g in got)
        back = ff.call(*args, out=outs if len(outs) > 1 else outs[0])
        assert (back is outs) if len(outs) > 1 else (back is outs[0])
        for g, o in zip(got, outs):
            np.testing.assert_array_equal(g, o)
        with pytest.raises((TypeError, ValueError)):
            ff(*args[:-1]) if len(args) > 1 else ff(args[0], args[0])


@needs_cc
def test_dynamics_against_pinocchio(cache):
    pin = pytest.importorskip("pinocchio")
    from equipoise.export.pinocchio import to_pinocchio
    model = planar_chain([1.0, 0.7, 1.2, 0.5, 0.9, 1.1, 0.8, 0.6], [1.0, 2.0, 0.5, 1.5, 1.0, 0.8, 1.2, 0.9])
    ex = to_pinocchio(model)
    perm, data = ex.v_index, ex.model.createData()
    dyn = Dynamics(model)
    fd, rnea, M = dyn.fd, dyn.rnea, dyn.M
    del dyn
    gc.collect()  # the calls own their buffers
    rng = np.random.default_rng(5)
    a = np.empty(model.nv)
    for _ in range(5):
        q, v, u = rng.normal(size=(3, model.nv))
        qp, vp, up = (np.zeros(model.nv) for _ in range(3))
        qp[perm], vp[perm], up[perm] = q, v, u
        assert fd(q, v, u, out=a) is a
        ref = np.asarray(pin.aba(ex.model, data, qp, vp, up))[perm]
        np.testing.assert_allclose(a, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
        ref = np.asarray(pin.rnea(ex.model, data, qp, vp, up))[perm]
        np.testing.assert_allclose(rnea(q, v, u), ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
        Mp = np.asarray(pin.crba(ex.model, data, qp))
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(M(q), Mp[np.ix_(perm, perm)], rtol=1e-10, atol=1e-12)


def test_unknown_site(cache):
    with pytest.raises(KeyError):
        Dynamics(planar_chain([1.0], [1.0])).site("nowhere")
