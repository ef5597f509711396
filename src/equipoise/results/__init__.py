"""Results with a status and named arrays; file formats; comparisons; figures; animation; reports.

Submodules (imported on demand, so that ``import equipoise`` stays light):
``compare`` (errors on a common grid, ``errors.csv``, fitted orders), ``plots``,
``animation``, ``report`` (self-contained HTML), ``rundir`` (a run folder),
``hdf5`` and ``opensim`` (file formats behind :meth:`Trajectory.save`).
"""

from .atomic import atomic_output, atomic_write_bytes, atomic_write_text
from .trajectory import WRENCH_COMPONENTS, Trajectory, package_versions, write_json

__all__ = ["Trajectory", "WRENCH_COMPONENTS", "atomic_output", "atomic_write_bytes", "atomic_write_text",
           "package_versions", "write_json"]
