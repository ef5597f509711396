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
  identity (path and ``--version``), the flags and the CasADi version.  The
  flags are :func:`default_flags` unless the caller names them: ``-O1``, or
  ``-Og`` for very long sources (same run speed, half the build time).  Its
  file is ``<key>.so``, beside ``<key>.json`` which records the key and the
  SHA-256 of the library's bytes.
* A library is loaded only when the recorded key equals the requested key,
  the file is a regular file owned by the current user that nobody else can
  write, and its SHA-256 equals the recorded one.  Otherwise it is rebuilt.
* What is hashed is what is loaded: the file is opened once, hashed through
  that descriptor and loaded through it (``/proc/self/fd``), so replacing
  the directory entry after the check changes nothing (no time-of-check to
  time-of-use window).  A freshly built library is likewise loaded through
  the descriptor of the file the compiler wrote.  Where ``/proc/self/fd``
  does not exist (not Linux), the verified path is loaded.
* Builds are reproducible (the source is compiled under a fixed name in a
  private temporary folder), so two processes building the same kernel at
  once write identical bytes; each renames its result into place
  atomically.
* Generated code is for one step or one evaluation, never for a long
  unrolled loop: loops stay in ``mapaccum``/``map`` over the compiled step.

* Every folder above the cache must be owned by root or the user and not
  writable by others unless sticky (as OpenSSH checks ``~/.ssh``).
* A cache that cannot be created or written (a read-only file system) is
  not an error: the kernels run in the VM, and one warning says why.

Environment: ``EQUIPOISE_COMPILE=0`` forces the VM (one warning says so);
``EQUIPOISE_CC`` picks the compiler (default ``gcc``, then ``cc``); a
compiler named there that does not exist is a :class:`CompilationError`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import stat
import tempfile
import threading
from pathlib import Path

import casadi as ca
# DEFAULT_FLAGS, Compiler and find_compiler are also this module's names (callers import them from here)
from equipoise.codegen.compiler import DEFAULT_FLAGS, Compiler, _units, compile_units, default_flags, find_compiler
from equipoise.errors import CacheSecurityError, CompilationError

log = logging.getLogger("equipoise.codegen.cache")


def cache_dir() -> Path:
    env = os.environ.get("EQUIPOISE_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "equipoise" / "kernels"


def check_ancestors(path: Path) -> None:
    """Refuse ``path`` if any folder above it could let another user replace it (OpenSSH's StrictModes).

    Each ancestor must be owned by root or the current user, and writable by
    nobody else unless it is sticky (``/tmp``: others may add entries but not
    rename or remove ours).
    """
    me = os.getuid()
    for parent in Path(os.path.realpath(path)).parents:
        st = parent.stat()
        if st.st_uid not in (0, me):
            raise CacheSecurityError(f"kernel cache {path}: the folder {parent} above it is owned by uid "
                                     f"{st.st_uid}, neither root nor you ({me})")
        if st.st_mode & 0o022 and not st.st_mode & stat.S_ISVTX:
            raise CacheSecurityError(f"kernel cache {path}: the folder {parent} above it is writable by others "
                                     f"(mode {oct(st.st_mode & 0o7777)}) and not sticky")


def ensure_private_dir(path: Path) -> Path:
    """Create ``path`` with mode 0700 if needed; refuse it unless it and every folder above it are safe.

    ``path`` must be ours and private (0700), every ancestor as
    :func:`check_ancestors` requires.  An ``OSError`` (a read-only file
    system) is the caller's: :func:`load_library_or_none` falls back to the VM.
    """
    if not path.is_dir():
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = path.lstat()
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise CacheSecurityError(f"kernel cache {path} is not a plain directory")
    if st.st_uid != os.getuid():
        raise CacheSecurityError(f"kernel cache {path} is owned by uid {st.st_uid}, not by you ({os.getuid()})")
    if st.st_mode & 0o077:
        raise CacheSecurityError(
            f"kernel cache {path} has mode {oct(st.st_mode & 0o777)}; it must be private (0700): chmod 700 {path}")
    check_ancestors(path)
    return path


def _sha256_fd(fd: int) -> str:
    """SHA-256 of the whole file behind ``fd`` (read from offset 0; the offset is left unchanged)."""
    h = hashlib.sha256()
    offset = 0
    while True:
        chunk = os.pread(fd, 1 << 20, offset)
        if not chunk:
            return h.hexdigest()
        h.update(chunk)
        offset += len(chunk)


def generate_source(f: ca.Function) -> str:
    """The C source of ``f`` alone (one call, no loops added)."""
    with tempfile.TemporaryDirectory() as tmp:
        name = f"{f.name()}.c"
        cg = ca.CodeGenerator(name, {"with_header": False, "casadi_real": "double"})
        cg.add(f)
        cg.generate(tmp + os.sep)  # a prefix, not a chdir: the process's working directory never moves
        return Path(tmp, name).read_text()


def cache_key(source, compiler: Compiler, flags) -> str:
    h = hashlib.sha256()
    units = _units(source)
    # one unit hashes as before; several as a count and each unit in turn
    parts = units if len(units) == 1 else (f"{len(units)} units", *units)
    for part in (*parts, compiler.path, compiler.version, " ".join(flags), ca.__version__):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


_O_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_O_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def _open_verified(directory: Path, key: str) -> tuple[int, str] | None:
    """``(descriptor, sha256)`` of the cached library for ``key`` if, and only if, it may be loaded.

    The file must be a regular file (not a link) owned by the current user and
    writable by nobody else, and the SHA-256 of the bytes behind the returned
    descriptor must equal the one recorded for ``key``.  The caller owns the
    descriptor (see :func:`_loaded`).
    """
    so, meta = directory / f"{key}.so", directory / f"{key}.json"
    try:
        rec = json.loads(meta.read_text())
    except (OSError, ValueError):
        return None
    try:
        fd = os.open(so, os.O_RDONLY | _O_NOFOLLOW | _O_CLOEXEC)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
            log.warning("equipoise: ignoring cached kernel %s: not a regular file of yours, or writable by "
                        "others (mode %s); rebuilding", so.name, oct(st.st_mode & 0o777))
        elif rec.get("key") != key or rec.get("so_sha256") != (digest := _sha256_fd(fd)):
            log.warning("equipoise: ignoring cached kernel %s: its recorded hash does not match; rebuilding",
                        so.name)
        else:
            return fd, digest
    except OSError:
        pass
    os.close(fd)
    return None


def _verified_path(directory: Path, key: str) -> Path | None:
    """The cached library for ``key`` if its checks pass (see :func:`_open_verified`); loads nothing."""
    found = _open_verified(directory, key)
    if found is None:
        return None
    os.close(found[0])
    return directory / f"{key}.so"


# Descriptors of the libraries loaded through /proc/self/fd, by file identity: they stay open for the
# life of the process, so that no other library is ever opened under the same name (the dynamic loader
# returns an already loaded library when the name matches).
_HELD: dict[tuple[int, int], tuple[int, str]] = {}
_HELD_LOCK = threading.Lock()


def _loaded(fd: int, digest: str, path: Path, loader):
    """``loader(name)`` on the verified file behind ``fd`` (whose SHA-256 is ``digest``).

    ``name`` is ``/proc/self/fd/./<n>`` for a descriptor of that very file,
    whatever happened to ``path`` since (the ``./`` gives the name a dot, so
    that CasADi adds no ``.so`` suffix).  Without ``/proc`` it is ``path``.
    """
    if not os.path.isdir("/proc/self/fd"):
        os.close(fd)
        return loader(str(path))
    st = os.fstat(fd)
    ident = (st.st_dev, st.st_ino)
    with _HELD_LOCK:
        held = _HELD.get(ident)
        if held is not None and held[1] == digest:
            os.close(fd)  # the same verified file is already held: load it under its held name
            fd = held[0]
        else:
            _HELD[ident] = (fd, digest)
    return loader(f"/proc/self/fd/./{fd}")


def _build(source, *, label: str, flags, directory: Path, key: str, compiler: Compiler) -> tuple[int, str]:
    """Compile ``source`` reproducibly, rename the library to ``<key>.so``, record it; return ``(fd, sha256)``."""
    final = directory / f"{key}.so"
    with tempfile.TemporaryDirectory(prefix=".build-", dir=directory) as tmp:
        # fixed file names compiled from inside the folder: no temporary name ends up in the library
        compile_units(_units(source), flags, tmp, compiler, label)
        built = Path(tmp, "kernel.so")
        os.chmod(built, 0o700)
        fd = os.open(built, os.O_RDONLY | _O_CLOEXEC)
        try:
            digest = _sha256_fd(fd)
            os.replace(built, final)
            fd_m, tmp_m = tempfile.mkstemp(prefix=".meta-", suffix=".json", dir=directory)
            with os.fdopen(fd_m, "w") as fh:
                json.dump({"key": key, "so_sha256": digest, "function": label, "compiler": compiler.version,
                           "flags": list(flags), "casadi": ca.__version__}, fh)
            os.replace(tmp_m, directory / f"{key}.json")
        except BaseException:
            os.close(fd)
            raise
    log.debug("equipoise: compiled kernel %s (%s)", label, key[:12])
    return fd, digest


def _library_fd(source: str, *, label: str, flags, directory: Path | None,
                compiler: Compiler) -> tuple[int, str, Path]:
    d = ensure_private_dir(directory or cache_dir())
    flags = default_flags(source, flags)
    key = cache_key(source, compiler, flags)
    found = _open_verified(d, key)
    if found is None:
        found = _build(source, label=label, flags=flags, directory=d, key=key, compiler=compiler)
    return (*found, d / f"{key}.so")


def load_library(source: str, loader, *, label: str, flags=None, directory: Path | None = None,
                 compiler: Compiler):
    """Compile C ``source`` (or reuse a verified cached build) and return ``loader(name)``.

    ``loader`` opens a shared library by name (``ctypes.CDLL``, or
    ``lambda name: casadi.external(f, name)``); it receives a name of the very
    file that was verified or built, so nothing can be swapped in between.
    """
    fd, digest, path = _library_fd(source, label=label, flags=flags, directory=directory, compiler=compiler)
    return _loaded(fd, digest, path, loader)


def load_library_or_none(source: str, loader, *, label: str, flags=None, directory: Path | None = None,
                         compiler: Compiler):
    """:func:`load_library`, or ``None`` (logged once) when the cache cannot be created or written.

    A read-only file system is no reason to refuse a run: the caller falls back
    to CasADi's VM.  A cache that is not safe (:class:`CacheSecurityError`) or a
    compiler that fails (:class:`CompilationError`) still raise.
    """
    try:
        return load_library(source, loader, label=label, flags=flags, directory=directory, compiler=compiler)
    except CacheSecurityError:
        raise
    except OSError as exc:
        log_fallback(f"the kernel cache {directory or cache_dir()} cannot be written ({exc.strerror or exc})")
        return None


def lookup_library(source: str, *, flags=None, directory: Path | None = None,
                   compiler: Compiler) -> Path | None:
    """The verified cached library of ``source``, or ``None`` when it is not built (compiles nothing)."""
    d = ensure_private_dir(directory or cache_dir())
    return _verified_path(d, cache_key(source, compiler, default_flags(source, flags)))


def build_library(source: str, *, label: str, flags=None, directory: Path | None = None,
                  compiler: Compiler) -> Path:
    """Compile C ``source`` into the private cache (or reuse a verified build); return the library's path.

    For loading, prefer :func:`load_library`: opening the path again later
    re-opens whatever the directory holds then.
    """
    fd, _, path = _library_fd(source, label=label, flags=flags, directory=directory, compiler=compiler)
    os.close(fd)
    return path


def prebuild(jobs, *, flags=None, directory: Path | None = None, compiler: Compiler | None = None,
             threads: int | None = None) -> None:
    """Compile the C sources ``jobs`` (``(source, label)`` pairs) that the cache lacks, in parallel.

    A caller that will need several libraries (a run and its output loops)
    builds them at once: each gcc is a process of its own, so the builds
    overlap on a machine with several cores.  Only files and processes are
    touched in the threads (no CasADi); loading stays with the callers, which
    then find verified builds.
    """
    cc = compiler or find_compiler()
    if cc is None:
        return
    d = ensure_private_dir(directory or cache_dir())
    todo = [(src, label) for src, label in jobs
            if _verified_path(d, cache_key(src, cc, default_flags(src, flags))) is None]
    if len(todo) < 2:  # nothing to overlap: the callers build it as usual
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(min(len(todo), threads or os.cpu_count() or 1)) as pool:
        for fut in [pool.submit(build_library, src, label=label, flags=flags, directory=d, compiler=cc)
                    for src, label in todo]:
            fut.result()


def compiled(f: ca.Function, *, flags=None, directory: Path | None = None,
             compiler: Compiler | None = None) -> ca.Function:
    """``f`` compiled to C and loaded from the private cache; ``f`` itself without a compiler."""
    cc = compiler or find_compiler()
    if cc is None:
        log_fallback()
        return f
    lib = load_library_or_none(generate_source(f), lambda name: ca.external(f.name(), name), label=f.name(),
                               flags=flags, directory=directory, compiler=cc)
    return f if lib is None else lib


_fallback_logged: set[str] = set()


def log_fallback(reason: str = "no C compiler found (or EQUIPOISE_COMPILE=0)") -> None:
    """One warning per reason per process: kernels run in CasADi's VM (same results, slower)."""
    if reason not in _fallback_logged:
        _fallback_logged.add(reason)
        log.warning("equipoise: %s; kernels run in CasADi's virtual machine: same results, slower", reason)
