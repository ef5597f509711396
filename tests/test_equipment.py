"""The equipment descriptions: immutable once built, every parameter checked when built."""

import numpy as np
import pytest

from equipoise import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper, assemble, planar_chain
from equipoise.model import InvalidModelError


def _all_types():
    return [SpringMassDamper("smd", "tip1", mass=0.2, k=1000.0, c=30.0),
            PointMassSpring("pack", "tip1", mass=0.5, k=(300, 400, 500), c=1.0),
            Pendulum("pend", "tip1", mass=0.4, length=0.3, elastic=True, k_rod=800.0),
            RigidPayload("tool", "tip1", mass=0.7, com=(0.05, 0.0, 0.0), I_c=np.diag([1e-3, 2e-3, 2.5e-3]))]


@pytest.mark.parametrize("item", _all_types(), ids=lambda e: e.kind)
def test_equipment_is_immutable(item):
    """Its subtree is built once and cached: a parameter changed afterwards would silently not
    take effect (the cached tree kept the old mass), so changing one is refused."""
    mass = item.tree((0.0, 0.0, -9.81)).total_mass()
    with pytest.raises(AttributeError, match="immutable"):
        item.mass = 5.0
    with pytest.raises(AttributeError, match="immutable"):
        item.site = "tip2"
    for value in vars(item).values():
        if isinstance(value, np.ndarray):
            with pytest.raises(ValueError, match="read-only"):
                value.reshape(-1)[0] = 1.0
    assert item.tree((0.0, 0.0, -9.81)).total_mass() == mass == pytest.approx(item.mass)


@pytest.mark.parametrize("build, message", [
    (lambda: SpringMassDamper("smd", "tip1", mass=0.2, k=1.0, c=1.0, r0=np.nan), "smd.r0"),
    (lambda: Pendulum("p", "tip1", mass=0.2, length=1.0, phi0=np.inf), "p.phi0"),
    (lambda: PointMassSpring("pk", "tip1", mass=0.2, k=1.0, c=1.0, rest=(0.0, np.nan, 0.0)), "pk.rest"),
    (lambda: PointMassSpring("pk", "tip1", mass=0.2, k=(1.0, 2.0), c=1.0), "pk.k"),
    (lambda: RigidPayload("t", "tip1", mass=0.2, com=(np.inf, 0.0, 0.0)), "t.com"),
    (lambda: RigidPayload("t", "tip1", mass=0.2, I_c=np.diag([1.0, 1.0, 3.0])), "triangle inequality"),
])
def test_bad_parameters_are_refused_when_the_item_is_built(build, message):
    """Not later, when it is assembled, in terms of its internal subtree."""
    with pytest.raises((ValueError, InvalidModelError), match=message):
        build()


def test_one_item_serves_several_systems():
    """Immutable items are shared safely: the same object in two assemblies."""
    smd = SpringMassDamper("smd", "tip1", mass=0.2, k=1000.0, c=30.0)
    a = assemble(planar_chain([1.0], [1.0]), [smd])
    b = assemble(planar_chain([1.0], [2.0]), [smd])
    assert a.model.body_index("smd.mass") == b.model.body_index("smd.mass") == 1
