"""The equipment interface: one narrow contract that every secondary system meets.

An item of equipment is a small kinematic tree whose base is its attachment
site (Featherstone's moving base).  A type only has to say what that tree is
(:meth:`Equipment.subtree`); everything else follows from the one dynamics
kernel, so the *same* definition serves

1. the monolithic assembly (the subtree is grafted onto the body,
   :func:`equipoise.system.assembly.assemble`);
2. the driven, separate solve (:meth:`Equipment.rhs` from the site's
   :class:`~equipoise.dynamics.records.AttachmentKinematics`);
3. optimization (the same symbolic expressions inside an NLP).

Contract for implementers
-------------------------
1. ``name`` and ``site`` identify the item and where it is attached.
2. :meth:`subtree(gravity) <Equipment.subtree>` returns a
   :class:`~equipoise.model.Model` whose root joints have ``parent=None``: the
   base is the site frame (x, y, z of the site).  Joint names become
   coordinates ``<name>.<joint>`` in assembled results.  ``gravity`` is the
   world gravity of the body's model, passed through: an item has none of its
   own, and every method that depends on it takes it as a required argument.
3. Passive elements (springs, dampers) are joint springs of the subtree.
4. :meth:`initial_state` returns ``[q_e; v_e]`` for the default start.
5. ``__init__`` checks and stores the parameters.  Once it returns, the item
   is immutable (its subtree is built, checked and cached then): setting an
   attribute raises ``AttributeError``, and array parameters are read-only.

Everything crossing the boundary is the attachment kinematics record (in)
and the :class:`~equipoise.dynamics.records.Wrench` on the body (out).
"""

from __future__ import annotations

from abc import ABCMeta, abstractmethod

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.model.description import Model
from equipoise.dynamics.records import AttachmentKinematics, Wrench


class _FrozenAfterInit(ABCMeta):
    """Builds and checks an item's subtree when it is constructed, then freezes the item."""

    def __call__(cls, *args, **kwargs):
        item = super().__call__(*args, **kwargs)
        item._layout()  # a parameter the subtree refuses is reported now, not at assembly
        for value in vars(item).values():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
        object.__setattr__(item, "_frozen", True)
        return item


class Equipment(metaclass=_FrozenAfterInit):
    """Base class of every equipment type (see the module docstring for the contract)."""

    kind: str = "equipment"

    def __init__(self, name: str, site: str):
        self.name = str(name)
        self.site = str(site)
        self._trees: dict[tuple, Model] = {}

    def __setattr__(self, attr: str, value) -> None:
        if getattr(self, "_frozen", False):
            raise AttributeError(f"{type(self).__name__} '{self.name}' is immutable (its subtree is built and "
                                 f"cached): make a new one instead of setting '{attr}'")
        object.__setattr__(self, attr, value)

    def tree(self, gravity) -> Model:
        """:meth:`subtree` under ``gravity`` (the body model's, world axes), built once per gravity vector."""
        key = tuple(float(g) for g in np.asarray(gravity, float).reshape(3))
        if key not in self._trees:
            self._trees[key] = self.subtree(np.array(key))
        return self._trees[key]

    def _layout(self) -> Model:
        """The subtree for the questions gravity does not change: coordinates, names, units, masses.

        Built without gravity so that nothing physical can be read from it by mistake.
        """
        return self.tree(np.zeros(3))

    # -- what a type provides -------------------------------------------------
    @abstractmethod
    def subtree(self, gravity) -> Model:
        """The equipment as a tree whose base is the site frame, under world ``gravity``."""

    def initial_state(self) -> np.ndarray:
        """Default initial ``[q_e; v_e]``: every coordinate zero, at rest."""
        return np.zeros(2 * self.nq)

    def parameters(self) -> dict:
        """Physical parameters, for summaries and reports."""
        return {}

    def parameter_paths(self) -> dict[str, tuple[str, str]]:
        """Parameters that batches may vary symbolically: name -> (``"mass"|"k"|"c"``, subtree element)."""
        return {}

    # -- what follows from the subtree --------------------------------------
    @property
    def nq(self) -> int:
        return self._layout().nq

    @property
    def nx(self) -> int:
        return 2 * self.nq

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Coordinates as they appear in results: ``<name>.<joint>``."""
        return tuple(f"{self.name}.{c}" for c in self._layout().coordinate_names)

    def accelerations(self, x_e, kin: AttachmentKinematics, *, gravity):
        """``a_e``: the equipment's accelerations when its site moves as ``kin`` under world ``gravity``."""
        tree = self.tree(gravity)
        n = tree.nq
        q, v = x_e[:n], x_e[n:]
        return K.forward_dynamics(tree, q, v, ca.DM.zeros(n, 1), base=K.Base.from_site(kin))

    def rhs(self, x_e, kin: AttachmentKinematics, *, gravity):
        """Continuous right-hand side ``d/dt [q_e; v_e]`` driven by the site kinematics."""
        n = self.tree(gravity).nq
        return ca.vertcat(x_e[n:], self.accelerations(x_e, kin, gravity=gravity))

    def wrench(self, x_e, kin: AttachmentKinematics, *, gravity, a_e=None) -> Wrench:
        """The wrench the equipment exerts on the body at the site (world axes).

        ``a_e`` defaults to the equipment's own driven accelerations; pass a
        prescribed one (as the §3.5 driven-primary solve does) to use it.
        """
        tree = self.tree(gravity)
        n = tree.nq
        q, v = x_e[:n], x_e[n:]
        base = K.Base.from_site(kin)
        if a_e is None:  # driven: one ABA pass gives the accelerations and the force on the base
            _, f0 = K.forward_dynamics_base_force(tree, q, v, ca.DM.zeros(n, 1), base=base)
        else:
            _, f0 = K.rnea(tree, q, v, a_e, base=base, return_base_force=True)
        # f0: force of the base (body) on the tree, base coordinates about the site.
        R = base.R_W0
        return Wrench(f_W=-ca.mtimes(R, f0[3:6]), n_W=-ca.mtimes(R, f0[0:3]))

    def energy(self, x_e, kin: AttachmentKinematics, *, gravity):
        """Kinetic, gravitational and spring energy of the equipment (J), absolute."""
        tree = self.tree(gravity)
        n = tree.nq
        base = K.Base.from_site(kin)
        return K.kinetic_energy(tree, x_e[:n], x_e[n:], base=base) + K.potential_energy(tree, x_e[:n], base=base)

    def dissipation(self, x_e):
        """Power dissipated in the equipment's dampers (W, ≥ 0); gravity does not enter."""
        tree = self._layout()
        return K.dissipated_power(tree, x_e[tree.nq:])

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.parameters().items())
        return f"{type(self).__name__}(name={self.name!r}, site={self.site!r}, {params})"

    def with_symbolic(self, values) -> "SymbolicEquipment":
        """The same item with some of its :meth:`parameter_paths` as CasADi symbols or expressions.

        ``values`` maps parameter names (``"k"``, ``"mass"``, ...) to SX; every
        method then builds expressions in them, so one compiled Function serves
        every value (a co-simulation over many variants, a design sensitivity).
        """
        return SymbolicEquipment(self, values)


class SymbolicEquipment(Equipment):
    """An item whose subtree carries symbolic parameters (see :meth:`Equipment.with_symbolic`)."""

    def __init__(self, item: Equipment, values):
        paths = item.parameter_paths()
        unknown = [k for k in values if k not in paths]
        if unknown:
            raise KeyError(f"'{item.name}' can vary {', '.join(paths) or 'nothing'}, not {', '.join(unknown)}")
        self.item = item
        self.overrides = {paths[k]: v for k, v in values.items()}
        self.kind = item.kind
        super().__init__(item.name, item.site)

    def subtree(self, gravity) -> Model:
        return self.item.subtree(gravity).with_symbolic(self.overrides)

    def initial_state(self) -> np.ndarray:
        return self.item.initial_state()

    def parameters(self) -> dict:
        return self.item.parameters()
