"""Results as data: the :class:`Trajectory` record (named arrays, units, meta, status), its files, comparisons.

Every mode returns a :class:`Trajectory`, so this package sits at the bottom of the layers and
imports nothing else of equipoise.  Submodules: ``compare`` (errors on a common grid,
``errors.csv``, fitted orders), ``hdf5`` and ``opensim`` (file formats behind
:meth:`Trajectory.save`), ``atomic`` (atomic writes).  Figures, animations, reports and run
folders are in :mod:`equipoise.report`.
"""

from equipoise.results.atomic import atomic_output, atomic_write_bytes, atomic_write_text
from equipoise.results.jsonable import write_json
from equipoise.results.trajectory import WRENCH_COMPONENTS, Trajectory, package_versions

__all__ = ["Trajectory", "WRENCH_COMPONENTS", "atomic_output", "atomic_write_bytes", "atomic_write_text",
           "package_versions", "write_json"]
