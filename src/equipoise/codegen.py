"""Compiled kernels: CasADi code generation, gcc, and a cache that cannot be poisoned.

:func:`compiled` turns a ``casadi.Function`` into a Function backed by a
shared library generated from it (``casadi.CodeGenerator`` + the C compiler),
or returns the original (CasADi's virtual machine) when no compiler is
present or compilation is switched off.  Both paths give the same numbers.

The cache
---------
* It lives in the user's cache directory (``$EQUIPOISE_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/equipoise/kernels``, else ``~/.cache/equipoise/kernels``),
  created with mode 0700.  A directory that is not owned by the current user
  or that others can write to is refused (:class:`CacheSecurityError`).
* A library's key is the SHA-256 of the generated C source, the compiler's
  identity (path and ``--version``) and the flags.  Its file is
  ``<key>.so``, beside ``<key>.json`` which records the key and the SHA-256
  of the library's bytes.
* A library is loaded only when the recorded key equals the requested key
  and the file's SHA-256 equals the recorded one: a file dropped or altered
  there is never loaded; it is rebuilt (atomically: compile to a temporary
  name, then rename).
* Generated code is for one step or one evaluation, never for a long
  unrolled loop: loops stay in ``mapaccum``/``map`` over the compiled step.

Environment: ``EQUIPOISE_COMPILE=0`` forces the VM; ``EQUIPOISE_CC`` picks
the compiler (default ``gcc``, then ``cc``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import stat
import subprocess
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca

log = logging.getLogger("equipoise.codegen")

# -Bsymbolic: calls inside a library bind to its own symbols (glibc exports a legacy `step`)
DEFAULT_FLAGS = ("-O2", "-fPIC", "-shared", "-fno-math-errno", "-Wl,-Bsymbolic")


class CacheSecurityError(RuntimeError):
    """The kernel cache directory is not private to the current user."""


class CompilationError(RuntimeError):
    """The C compiler failed on generated code (its stderr is attached)."""


@dataclass(frozen=True)
class Compiler:
    path: str
    version: str


def cache_dir() -> Path:
    env = os.environ.get("EQUIPOISE_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "equipoise" / "kernels"


def ensure_private_dir(path: Path) -> Path:
    """Create ``path`` with mode 0700 if needed; refuse it unless it is ours and private."""
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = path.lstat()
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise CacheSecurityError(f"kernel cache {path} is not a plain directory")
    if st.st_uid != os.getuid():
        raise CacheSecurityError(f"kernel cache {path} is owned by uid {st.st_uid}, not by you ({os.getuid()})")
    if st.st_mode & 0o077:
        raise CacheSecurityError(
            f"kernel cache {path} has mode {oct(st.st_mode & 0o777)}; it must be private (0700): chmod 700 {path}")
    return path


@lru_cache(maxsize=4)
def find_compiler(name: str | None = None) -> Compiler | None:
    """The C compiler to use, or ``None`` when there is none."""
    if os.environ.get("EQUIPOISE_COMPILE", "1").strip().lower() in ("0", "no", "false", "off"):
        return None
    candidates = [name] if name else [os.environ.get("EQUIPOISE_CC") or "gcc", "cc"]
    for c in candidates:
        p = shutil.which(c) if c else None
        if p:
            try:
                v = subprocess.run([p, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()
            except (OSError, subprocess.SubprocessError):
                continue
            return Compiler(p, v[0] if v else "unknown")
    return None


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def generate_source(f: ca.Function) -> str:
    """The C source of ``f`` alone (one call, no loops added)."""
    with tempfile.TemporaryDirectory() as tmp:
        name = f"{f.name()}.c"
        cg = ca.CodeGenerator(name, {"with_header": False, "casadi_real": "double"})
        cg.add(f)
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            cg.generate()
        finally:
            os.chdir(cwd)
        return Path(tmp, name).read_text()


def cache_key(source: str, compiler: Compiler, flags) -> str:
    h = hashlib.sha256()
    for part in (source, compiler.path, compiler.version, " ".join(flags), ca.__version__):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _verified_path(directory: Path, key: str) -> Path | None:
    """The cached library for ``key`` if, and only if, its recorded hashes match."""
    so, meta = directory / f"{key}.so", directory / f"{key}.json"
    if not (so.is_file() and meta.is_file()):
        return None
    try:
        rec = json.loads(meta.read_text())
    except (OSError, ValueError):
        return None
    if rec.get("key") != key or rec.get("so_sha256") != _sha256_file(so):
        log.warning("equipoise: ignoring cached kernel %s: its recorded hash does not match; rebuilding", so.name)
        return None
    return so


def lookup_library(source: str, *, flags=DEFAULT_FLAGS, directory: Path | None = None,
                   compiler: Compiler) -> Path | None:
    """The verified cached library of ``source``, or ``None`` when it is not built (compiles nothing)."""
    d = ensure_private_dir(directory or cache_dir())
    return _verified_path(d, cache_key(source, compiler, flags))


def build_library(source: str, *, label: str, flags=DEFAULT_FLAGS, directory: Path | None = None,
                  compiler: Compiler) -> Path:
    """Compile C ``source`` to a shared library in the private cache (or reuse a verified one)."""
    d = ensure_private_dir(directory or cache_dir())
    key = cache_key(source, compiler, flags)
    hit = _verified_path(d, key)
    if hit is not None:
        return hit
    fd_c, tmp_c = tempfile.mkstemp(prefix=".src-", suffix=".c", dir=d)
    fd_so, tmp_so = tempfile.mkstemp(prefix=".lib-", suffix=".so", dir=d)
    os.close(fd_so)
    try:
        with os.fdopen(fd_c, "w") as fh:
            fh.write(source)
        res = subprocess.run([compiler.path, *flags, tmp_c, "-o", tmp_so, "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise CompilationError(f"{compiler.path} failed on generated code for '{label}':\n{res.stderr[-4000:]}")
        os.chmod(tmp_so, 0o700)
        digest = _sha256_file(Path(tmp_so))
        os.replace(tmp_so, d / f"{key}.so")
        fd_m, tmp_m = tempfile.mkstemp(prefix=".meta-", suffix=".json", dir=d)
        with os.fdopen(fd_m, "w") as fh:
            json.dump({"key": key, "so_sha256": digest, "function": label, "compiler": compiler.version,
                       "flags": list(flags), "casadi": ca.__version__}, fh)
        os.replace(tmp_m, d / f"{key}.json")
    finally:
        for t in (tmp_c, tmp_so):
            if os.path.exists(t):
                os.unlink(t)
    log.debug("equipoise: compiled kernel %s (%s)", label, key[:12])
    path = _verified_path(d, key)
    if path is None:  # pragma: no cover - only if the file changed under us
        raise CacheSecurityError(f"kernel {key}.so changed between compilation and loading")
    return path


def compiled(f: ca.Function, *, flags=DEFAULT_FLAGS, directory: Path | None = None,
             compiler: Compiler | None = None) -> ca.Function:
    """``f`` compiled to C and loaded from the private cache; ``f`` itself without a compiler."""
    cc = compiler or find_compiler()
    if cc is None:
        _log_fallback_once()
        return f
    path = build_library(generate_source(f), label=f.name(), flags=flags, directory=directory, compiler=cc)
    return ca.external(f.name(), str(path))


_fallback_logged = False


def _log_fallback_once() -> None:
    global _fallback_logged
    if not _fallback_logged:
        _fallback_logged = True
        log.warning("equipoise: no C compiler found (or EQUIPOISE_COMPILE=0); "
                    "kernels run in CasADi's virtual machine: same results, slower")
