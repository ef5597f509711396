"""Results with a status and named arrays; file formats; comparisons."""

from .atomic import atomic_write_bytes, atomic_write_text
from .trajectory import WRENCH_COMPONENTS, Trajectory, write_json

__all__ = ["Trajectory", "WRENCH_COMPONENTS", "atomic_write_bytes", "atomic_write_text", "write_json"]
