"""Many co-simulation variants through one compiled loop: each equals cosimulate on its rebuilt system.

The varied parameters ride in the item's state as constants, so the numbers
must be those of a system built with the values as constants: the same
arithmetic in the same order, agreement to 1e-12 (round-off of a reordered
expression at most).  Failures keep their type and name the variant.
"""

import numpy as np
import pytest

import equipoise as eq
from equipoise.coupling.errors import CouplingDivergedError
from equipoise.coupling.variants import CosimVariants, cosimulate_batch
from equipoise.errors import InputError
from equipoise.sweeps.variants import with_parameters


def _states(traj, system):
    return np.vstack([traj[c] for c in system.coordinate_names] + [traj[c + "_dot"] for c in system.coordinate_names])


@pytest.mark.parametrize("scheme", ["zoh", "implicit3-c1", "iterate2"])
def test_batch_equals_cosimulate_of_each_rebuilt_system(scheme):
    c = eq.get_case("two-link-smd", "horizontal")
    variants = {"smd.k": [400.0, 2500.0], "smd.c": [2.0, 40.0], "smd.mass": [0.1, 0.25]}  # zoh: added mass < 1
    res = cosimulate_batch(c.system, c.x0, variants=variants, t_end=0.3, dt=1e-3, scheme=scheme)
    assert res.states.shape == (2, c.system.nx, 301)
    for b in range(2):
        values = {k: v[b] for k, v in variants.items()}
        s = with_parameters(c.system, values)
        tr = eq.cosimulate(s, c.x0, t_end=0.3, dt=1e-3, scheme=scheme).trajectory
        X = _states(tr, s)
        np.testing.assert_allclose(res.states[b], X, rtol=1e-12, atol=1e-12 * np.abs(X).max())
    assert not np.allclose(res.states[0], res.states[1])  # the variants really differ


def _arm_system(*, k_y=400.0, tool_mass=0.4, k_hinge=2.0):
    arm = eq.planar_chain([0.7, 0.5], [1.0, 0.8])
    return eq.assemble(arm, [eq.Pendulum("tool", "tip1", mass=tool_mass, length=0.3, k_hinge=k_hinge, c_hinge=0.1),
                             eq.PointMassSpring("pack", "tip2", mass=0.5, k=(300.0, k_y, 500.0), c=1.0)])


def test_several_items_and_types_vary_at_once():
    """A pendulum's mass and hinge, a 3D pack's per-axis stiffness, on one arm with two items."""
    system = _arm_system()
    x0 = system.initial_state(q0=[-0.3, 0.4])
    variants = {"pack.k_y": [200.0, 900.0], "tool.mass": [0.3, 0.8], "tool.k_hinge": [0.5, 6.0]}
    res = cosimulate_batch(system, x0, variants=variants, t_end=0.2, dt=1e-3, scheme="implicit")
    for b in range(2):
        s = _arm_system(k_y=variants["pack.k_y"][b], tool_mass=variants["tool.mass"][b],
                        k_hinge=variants["tool.k_hinge"][b])
        X = _states(eq.cosimulate(s, x0, t_end=0.2, dt=1e-3, scheme="implicit").trajectory, s)
        np.testing.assert_allclose(res.states[b], X, rtol=1e-12, atol=1e-12 * np.abs(X).max())


def test_a_diverging_variant_raises_its_typed_error_naming_the_variant():
    c = eq.get_case("two-link-smd", "horizontal")
    runner = CosimVariants.of(c.system, ["smd.k"], scheme="zoh")
    runner.run(c.x0, [1000.0], t_end=0.2, dt=2e-3)  # fine
    with pytest.raises(CouplingDivergedError) as info:
        runner.run(c.x0, [1e7], t_end=0.2, dt=2e-3, where="variant 7")
    assert any("variant 7" in n and "smd.k = 1e+07" in n for n in info.value.__notes__)


@pytest.mark.parametrize("names, message", [(["smd.stiffness"], "can vary"), (["arm.k"], "no equipment 'arm'"),
                                            (["smd.k", "smd.k"], "each name once")])
def test_unknown_parameters_are_one_input_error(names, message):
    c = eq.get_case("two-link-smd")
    with pytest.raises(InputError, match=message):
        CosimVariants.of(c.system, names)


def test_a_value_the_item_would_refuse_is_refused_before_the_run():
    c = eq.get_case("two-link-smd")
    runner = CosimVariants.of(c.system, ["smd.mass"])
    with pytest.raises(InputError, match="must be > 0"):
        runner.run(c.x0, [-0.1], t_end=0.1, dt=1e-3)
