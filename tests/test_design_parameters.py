"""Design parameters as symbols: the symbolic model equals the model rebuilt with the numbers."""

import casadi as ca
import numpy as np
import pytest

from equipoise.design.parameters import resolve, symbolic_model
from equipoise.dynamics import kernel as K
from equipoise.equipment.types import Pendulum
from equipoise.prediction.tasks import lift_system
from equipoise.system.assembly import assemble
from test_design_sensitivity import _moved


def _id(model, q, v, a):
    return np.asarray(ca.DM(K.inverse_dynamics(model, ca.DM(q), ca.DM(v), ca.DM(a))), float).ravel()


@pytest.mark.parametrize("name, value", [("smd.mass", 0.37), ("smd.k", 1234.0), ("smd.c", 7.5), ("smd.r0", 0.05),
                                         ("smd.site_x", 0.61), ("smd.site_y", -0.04)])
def test_a_symbolic_parameter_at_a_value_is_the_rebuilt_model(name, value):
    system = lift_system()
    params = resolve(system, [name])
    th = ca.SX.sym("th", 1)
    q, v, a = (ca.SX.sym(s, system.nq) for s in "qva")
    f = ca.Function("id", [q, v, a, th], [K.inverse_dynamics(symbolic_model(system, params, th), q, v, a)])
    rng = np.random.default_rng(3)
    x = [rng.normal(size=system.nq) for _ in range(3)]
    got = np.asarray(f(*x, value), float).ravel()
    assert np.allclose(got, _id(_moved(system, name, value).model, *x), rtol=1e-12, atol=1e-12)
    assert not np.allclose(got, _id(system.model, *x), rtol=1e-6, atol=1e-9)  # it does change something


def test_a_pendulums_hinge_rest_angle_is_a_parameter():
    from equipoise.model.builders import planar_chain

    prim = planar_chain([0.5, 0.4], [1.0, 0.8], name="arm")
    pend = Pendulum("p", "tip2", mass=0.3, length=0.2, k_hinge=5.0, c_hinge=0.1, phi0=0.2)
    system = assemble(prim, [pend])
    (par,) = resolve(system, ["p.phi0"])
    assert par.kind == "q0" and par.unit == "rad" and par.nominal == pytest.approx(0.2)
    (k,) = resolve(system, ["p.k_hinge"])
    assert k.unit == "N m/rad"
