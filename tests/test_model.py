"""Model description: immutability, derived tables and the checks of ``check_model``."""

import numpy as np
import pytest

from equipoise.model import Body, Inertial, InvalidModelError, Joint, JointSpring, Model, Site, planar_chain


def test_planar_chain_uniform_rods():
    m = planar_chain([1.2, 0.9], [1.2, 0.8])
    assert m.coordinate_names == ("theta1", "theta2")
    b = m.bodies[1].inertial
    assert b.com.tolist() == [0.45, 0.0, 0.0]
    assert b.I_c[2, 2] == pytest.approx(0.8 * 0.9**2 / 12)
    assert m.parent == (-1, 0)
    assert m.site("tip2").p_BS.tolist() == [0.9, 0.0, 0.0]


def test_arrays_are_read_only():
    m = planar_chain([1.0], [1.0])
    with pytest.raises(ValueError):
        m.bodies[0].inertial.com[0] = 3.0
    with pytest.raises(AttributeError):
        m.name = "other"


def _one(**joint):
    kw = dict(name="j", kind="revolute", parent=None, child="b")
    kw.update(joint)
    return Model("m", (Body("b", Inertial(1.0, [0, 0, 0], np.eye(3) * 0.1)),), (Joint(**kw),))


@pytest.mark.parametrize(
    "joint, message",
    [
        (dict(axis=[0, 0, 0]), "zero-length axis"),
        (dict(axis=[0, 0, 2]), "unit length"),
        (dict(parent="nobody"), "no body 'nobody'"),
        (dict(spring=JointSpring(k=-1.0)), "spring.k: must be >= 0"),
        (dict(spring=JointSpring(c=-1.0)), "spring.c: must be >= 0"),
        (dict(lower=1.0, upper=0.0), "limits"),
        (dict(p_PJ=[np.nan, 0, 0]), "non-finite"),
        (dict(R_PJ=np.diag([1.0, 1.0, -1.0])), "not a rotation"),
    ],
)
def test_joint_problems(joint, message):
    with pytest.raises(InvalidModelError, match=message):
        _one(**joint)


def test_inertia_problems_and_all_listed_at_once():
    bad_tri = np.diag([1.0, 1.0, 3.0])  # 1 + 1 < 3
    asym = np.array([[1.0, 0.2, 0], [0, 1.0, 0], [0, 0, 1.0]])
    bodies = (Body("a", Inertial(1.0, [0, 0, 0], bad_tri)), Body("a", Inertial(-1.0, [0, 0, 0], asym)))
    joints = (Joint("j", "revolute", None, "a"), Joint("j", "revolute", "a", "a"))
    with pytest.raises(InvalidModelError) as info:
        Model("m", bodies, joints, (Site("s", "ghost"),))
    text = str(info.value)
    for msg in ("triangle inequality", "not symmetric", "mass: must be >= 0", "duplicate body name",
                "duplicate joint name", "sites[0].body: no body 'ghost'"):
        assert msg in text, msg
    assert len(info.value.problems) >= 6


def test_coordinate_without_inertia_is_refused():
    """A moving joint whose whole subtree has no mass and no inertia, or a slider whose subtree
    has no mass, gives a mass matrix singular at every configuration: refused when described,
    not left to fail later as a 'stiff' or 'non-finite' run."""
    rod = Inertial(1.0, [0.5, 0, 0], np.diag([0.0, 0.1, 0.1]))
    leaf = (Body("a", rod), Body("b", Inertial(0.0)))
    joints = (Joint("j1", "revolute", None, "a"), Joint("j2", "revolute", "a", "b", p_PJ=[1, 0, 0]))
    with pytest.raises(InvalidModelError, match=r"joints\[1\]: coordinate 'j2' moves no mass or inertia"):
        Model("m", leaf, joints)
    spinner = (Body("s", Inertial(0.0, [0, 0, 0], np.eye(3) * 0.1)),)
    with pytest.raises(InvalidModelError, match=r"joints\[0\]: coordinate 'p' moves no mass"):
        Model("m", spinner, (Joint("p", "prismatic", None, "s", axis=[1, 0, 0]),))
    # still fine: massless bodies whose subtree carries the inertia (a slider under a mass),
    # a massless body on a fixed joint, rotational inertia alone on a hinge
    Model("ok", (Body("slider", Inertial(0.0)), Body("mass", Inertial(1.0))),
          (Joint("x", "prismatic", None, "slider", axis=[1, 0, 0]),
           Joint("y", "prismatic", "slider", "mass", axis=[0, 1, 0])))
    Model("ok", (Body("a", rod), Body("tag", Inertial(0.0))),
          (Joint("j1", "revolute", None, "a"), Joint("w", "fixed", "a", "tag")))
    Model("ok", spinner, (Joint("h", "revolute", None, "s"),))


def test_coordinate_units_follow_the_joint_kind():
    bodies = (Body("a", Inertial(1.0, [0.5, 0, 0], np.eye(3) * 0.1)), Body("b", Inertial(1.0)),
              Body("c", Inertial(1.0)))
    joints = (Joint("hinge", "revolute", None, "a"), Joint("weld", "fixed", "a", "b"),
              Joint("slide", "prismatic", "b", "c", axis=[1, 0, 0]))
    assert Model("m", bodies, joints).coordinate_units == {"hinge": ("rad", "rad/s", "rad/s²"),
                                                           "slide": ("m", "m/s", "m/s²")}


def test_symbolic_overrides_name_real_parameters():
    """An override of a body or joint that does not exist, or of a spring on a fixed joint (which has
    no coordinate, so the value would be ignored), is refused."""
    import casadi as ca

    bodies = (Body("a", Inertial(1.0, [0.5, 0, 0], np.eye(3) * 0.1)), Body("b", Inertial(1.0)))
    joints = (Joint("hinge", "revolute", None, "a"), Joint("weld", "fixed", "a", "b"))
    m = Model("m", bodies, joints)
    s = ca.SX.sym("s")
    assert m.with_symbolic({("mass", "b"): s, ("k", "hinge"): s}).overrides[("k", "hinge")] is s
    for key in (("mass", "ghost"), ("k", "ghost"), ("c", "weld"), ("inertia", "a")):
        with pytest.raises(KeyError, match="cannot override"):
            m.with_symbolic({key: s})
