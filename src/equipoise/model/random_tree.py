"""Random kinematic trees, for cross-checks and benchmarks.

:func:`random_tree` draws a valid 3D :class:`~equipoise.model.Model` from a
seeded NumPy generator: random branching parents, revolute and prismatic
joints about random unit axes, some fixed joints, random placements and
rotations, and physically valid inertias (the principal moments of a solid
ellipsoid, which always satisfy the triangle inequality, in random axes).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from equipoise.model.description import Body, Inertial, Joint, JointSpring, Model, Site


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation matrix drawn uniformly (normalized Gaussian quaternion)."""
    w, x, y, z = (q := rng.normal(size=4)) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def random_unit(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def random_inertial(rng: np.random.Generator, *, mass_range=(0.2, 3.0), size=0.5) -> Inertial:
    """Mass, centre of mass and inertia of a solid ellipsoid with random half-axes and axes."""
    m = rng.uniform(*mass_range)
    a, b, c = rng.uniform(0.05, size, size=3)
    moments = m / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = random_rotation(rng)
    I_c = R @ np.diag(moments) @ R.T
    return Inertial(m, rng.uniform(-size, size, size=3), 0.5 * (I_c + I_c.T))


def random_tree(rng: np.random.Generator, n_bodies: int = 6, *, p_fixed: float = 0.2,
                p_prismatic: float = 0.35, kinds: Sequence[str] | None = None,
                parents: Sequence[int] | None = None, sites_per_body: int = 1, springs: bool = False,
                gravity=None, name: str = "random-tree") -> Model:
    """A random valid tree of ``n_bodies`` bodies (see the module docstring).

    Parents are drawn among the earlier bodies or the base, so the tree
    branches; joints are fixed with probability ``p_fixed`` and otherwise
    prismatic with probability ``p_prismatic``, else revolute.  Each body gets
    ``sites_per_body`` sites at random poses.  ``springs`` adds random joint
    spring-dampers.  ``gravity`` defaults to a random vector of 9.81 m/s².
    ``kinds`` and ``parents`` (body index, -1 for the base) force the joint
    kinds and the topology instead of drawing them.
    """
    if kinds is not None and len(kinds) != n_bodies:
        raise ValueError(f"random_tree: {len(kinds)} kinds for {n_bodies} bodies")
    if parents is not None and (len(parents) != n_bodies or any(not -1 <= p < i for i, p in enumerate(parents))):
        raise ValueError(f"random_tree: parents must give each body i a parent in [-1, i), got {parents}")
    bodies, joints, sites = [], [], []
    for i in range(n_bodies):
        parent = parents[i] if parents is not None else (-1 if i == 0 else int(rng.integers(-1, i)))
        u_fixed, u_kind = rng.random(2)
        kind = kinds[i] if kinds is not None else (
            "fixed" if u_fixed < p_fixed else ("prismatic" if u_kind < p_prismatic else "revolute"))
        spring = (JointSpring(k=rng.uniform(0.0, 50.0), c=rng.uniform(0.0, 2.0), q0=rng.uniform(-0.5, 0.5))
                  if springs and kind != "fixed" else None)
        bodies.append(Body(f"b{i}", random_inertial(rng)))
        joints.append(Joint(f"j{i}", kind, None if parent < 0 else f"b{parent}", f"b{i}",
                            axis=random_unit(rng), p_PJ=rng.uniform(-1.0, 1.0, size=3),
                            R_PJ=random_rotation(rng), spring=spring))
        for k in range(sites_per_body):
            sites.append(Site(f"s{i}_{k}", f"b{i}", rng.uniform(-0.8, 0.8, size=3), random_rotation(rng)))
    g = 9.81 * random_unit(rng) if gravity is None else np.asarray(gravity, float)
    return Model(name, tuple(bodies), tuple(joints), tuple(sites), gravity=g)
