"""MuJoCo's ``mj_step`` in a plain C loop: context for benchmark 2 (what ``rollout`` costs beyond the steps).

A six-line C library, compiled against the headers and the ``libmujoco``
that the ``mujoco`` wheel ships and cached like every generated kernel,
calls ``mj_step(m, d)`` ``n`` times on the Python bindings' own
``MjModel``/``MjData`` (their ``_address``), storing nothing.  It is the
cheapest way MuJoCo can run the steps; ``mujoco.rollout`` adds the state
copy per step and its thread-pool machinery.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from equipoise.codegen.cache import find_compiler, load_library

_SOURCE = r"""
/* equipoise benchmark 2: mj_step in a C loop (@VERSION@) */
#include <mujoco/mujoco.h>
__attribute__((visibility("default"))) void eqp_mj_steps(const mjModel* m, mjData* d, long long n) {
  for (long long k = 0; k < n; ++k) mj_step(m, d);
}
"""


def mj_step_loop():
    """``steps(model, data, n)``: ``n`` calls of ``mj_step``; ``None`` without a compiler or the wheel's files."""
    import mujoco

    cc = find_compiler()
    pkg = Path(mujoco.__file__).parent
    libs = sorted(pkg.glob("libmujoco.so*"))
    if cc is None or not libs or not (pkg / "include" / "mujoco" / "mujoco.h").is_file():
        return None
    flags = ("-O2", "-fPIC", "-shared", f"-I{pkg / 'include'}", "-Wl,--no-as-needed", f"-L{pkg}",
             f"-l:{libs[-1].name}", f"-Wl,-rpath,{pkg}")
    lib = load_library(_SOURCE.replace("@VERSION@", f"mujoco {mujoco.__version__}, {libs[-1]}"), ctypes.CDLL,
                       label="mj_step_loop", flags=flags, compiler=cc)
    fn = lib.eqp_mj_steps
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_longlong]
    fn.restype = None

    def steps(model, data, n: int) -> None:
        fn(model._address, data._address, int(n))

    return steps
