"""The C compiler, its flags, and compiling generated sources (one unit, or several at once).

:func:`find_compiler` picks the compiler (``EQUIPOISE_CC``, else ``gcc``, else
``cc``; ``EQUIPOISE_COMPILE=0`` none); :func:`default_flags` the flags a
source is compiled with; :func:`compile_units` runs it in a private folder
with fixed file names, so that builds are reproducible.  Caching, keys and
loading are :mod:`equipoise.codegen.cache`'s.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from equipoise.errors import CompilationError

# -Bsymbolic: calls inside a library bind to its own symbols (glibc exports a legacy `step`)
# -fno-semantic-interposition: the generated helpers (casadi_sq) are inlined, as -Bsymbolic binds them anyway
# (an N = 8 chain's RK4 run 9% faster, the same bits)
_COMMON = ("-fPIC", "-shared", "-fno-math-errno", "-fno-semantic-interposition", "-Wl,-Bsymbolic")
# -O1, not -O2: on the generated straight-line code the two run at the same speed (N = 2..128 chains,
# RK4 runs and output loops) and -O1 compiles in 0.6-0.8 of the time
DEFAULT_FLAGS = ("-O1", *_COMMON)
# Past this many characters of C in a unit (a 128-link chain's ODE: 355 kB), gcc's
# time goes into register allocation of one long function and grows faster than the code, while the run
# is bound by the dependent arithmetic: -Og builds the 128-link step in half the time of -O1 and runs it
# at the same speed (on an 8-link chain -Og runs 10-20% slower, and -O1 builds in half a second anyway)
LARGE_SOURCE = 250_000
LARGE_FLAGS = ("-Og", *_COMMON)


def default_flags(source, flags=None) -> tuple[str, ...]:
    """``flags``, or when the caller names none those ``source`` is compiled with (its longest unit decides,
    see :data:`LARGE_SOURCE`)."""
    if flags is not None:
        return tuple(flags)
    return LARGE_FLAGS if max(map(len, _units(source))) > LARGE_SOURCE else DEFAULT_FLAGS


@dataclass(frozen=True)
class Compiler:
    path: str
    version: str


@lru_cache(maxsize=4)
def find_compiler(name: str | None = None) -> Compiler | None:
    """The C compiler to use, or ``None`` when there is none."""
    if os.environ.get("EQUIPOISE_COMPILE", "1").strip().lower() in ("0", "no", "false", "off"):
        return None
    chosen = None if name else os.environ.get("EQUIPOISE_CC", "").strip() or None
    if chosen and not shutil.which(chosen):  # a compiler asked for by name is never silently replaced
        raise CompilationError(f"EQUIPOISE_CC={chosen}: no such compiler (not found, or not executable)")
    candidates = [name] if name else [chosen] if chosen else ["gcc", "cc"]
    for c in candidates:
        p = shutil.which(c) if c else None
        if p:
            try:
                v = subprocess.run([p, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()
            except (OSError, subprocess.SubprocessError):
                continue
            return Compiler(p, v[0] if v else "unknown")
    return None


def _units(source) -> tuple[str, ...]:
    """The translation units of ``source``: one C string, or a tuple of them (see :func:`_compile`)."""
    return (source,) if isinstance(source, str) else tuple(source)


def compile_units(units: tuple[str, ...], flags, tmp: str, compiler: Compiler, label: str) -> None:
    """``kernel.so`` in ``tmp`` from ``units``: one gcc, or one per unit at once (each a process, so they run
    on separate cores) and a link.  Fixed file names, so that builds are reproducible."""
    names = ["kernel.c"] + [f"kernel_{i}.c" for i in range(1, len(units))]
    for name, unit in zip(names, units):
        Path(tmp, name).write_text(unit)
    if len(units) == 1:
        res = subprocess.run([compiler.path, *flags, "kernel.c", "-o", "kernel.so", "-lm"], cwd=tmp,
                             capture_output=True, text=True)
        failed = [res.stderr] if res.returncode != 0 else []
    else:
        objects = [n[:-2] + ".o" for n in names]
        procs = [subprocess.Popen([compiler.path, *flags, "-c", n, "-o", o], cwd=tmp, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for n, o in zip(names, objects)]
        failed = [err for p, err in [(p, p.communicate()[1]) for p in procs] if p.returncode != 0]
        if not failed:
            res = subprocess.run([compiler.path, *flags, *objects, "-o", "kernel.so", "-lm"], cwd=tmp,
                                 capture_output=True, text=True)
            failed = [res.stderr] if res.returncode != 0 else []
    if failed:
        raise CompilationError(f"{compiler.path} failed on generated code for '{label}':\n{failed[0][-4000:]}")
