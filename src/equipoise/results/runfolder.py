"""A run's output folder as one unit: written aside, swapped in complete, checked when read.

Writing file by file into ``--out`` lets an interrupted or concurrent run
leave a folder that mixes two runs and looks complete (each file parses).
So every writer of a result folder goes through :func:`run_folder`::

    with run_folder(out) as tmp:      # a fresh hidden sibling of out, locked
        ...write every file into tmp...
    # here out is the complete new folder; the previous one is gone

1. ``OUT`` is locked against a second writer (``fcntl.flock`` on a hidden
   ``.OUT.lock`` beside it); a second writer gets :class:`RunFolderBusyError`
   at once;
2. the files go into a fresh ``.OUT.tmp-*`` sibling (the previous ``OUT``
   stays as it was until the end);
3. ``manifest.json`` is written last: every file's size and SHA-256;
4. the files and the folder are ``fsync``-ed, and the new folder is swapped
   with the old one in one ``renameat2(RENAME_EXCHANGE)`` (two renames where
   that call does not exist), and the old one removed.

A kill at any moment leaves either the old folder or the new one under
``OUT`` (and a hidden leftover that the next run removes).  Readers call
:func:`verify_run_folder`, which refuses a folder whose manifest is missing
or does not match its files.  A folder that is neither empty nor a result
folder is never replaced (``--out .`` must not swap a working directory away).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from equipoise.errors import InputError, ResultFileError

try:
    import fcntl
except ImportError:  # not POSIX: no lock (the folder swap still keeps a run whole)
    fcntl = None

MANIFEST = "manifest.json"
FORMAT = "equipoise-run-folder/1"


class RunFolderBusyError(InputError):
    """Another process is writing the same output folder."""


class RunFolderError(ResultFileError):
    """A result folder is incomplete, or its files are not the ones its run wrote."""


def _sha256(path: Path, *, sync: bool = False) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
        if sync:
            os.fsync(fh.fileno())
    return h.hexdigest()


def _files(folder: Path) -> list[Path]:
    """Every regular file under ``folder`` except the manifest itself and hidden leftovers."""
    out = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if any(part.startswith(".") for part in rel.parts) or rel.as_posix() == MANIFEST:
            continue
        if p.is_file() and not p.is_symlink():
            out.append(p)
    return out


def write_manifest(folder: str | Path, *, sync: bool = True) -> Path:
    """Write ``folder/manifest.json``: size and SHA-256 of every file under ``folder`` (written last)."""
    folder = Path(folder)
    files = {p.relative_to(folder).as_posix(): {"bytes": p.stat().st_size, "sha256": _sha256(p, sync=sync)}
             for p in _files(folder)}
    path = folder / MANIFEST
    tmp = folder / f".{MANIFEST}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump({"format": FORMAT, "files": files}, fh, indent=1, sort_keys=True)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def verify_run_folder(folder: str | Path, *, need: tuple[str, ...] = ()) -> dict:
    """The manifest of a complete result folder; :class:`RunFolderError` unless every listed file matches.

    ``need`` names files the caller will read: each must be listed.  Files
    not in the manifest are ignored (they are not the run's).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise RunFolderError(f"{folder}: no such result folder")
    path = folder / MANIFEST
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
        files = manifest["files"]
        if manifest.get("format") != FORMAT or not isinstance(files, dict):
            raise ValueError("unknown format")
    except FileNotFoundError:
        raise RunFolderError(f"{folder}: no {MANIFEST}: not a complete result folder (the run that wrote it "
                             f"was interrupted, or it was written by an older equipoise); run it again") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RunFolderError(f"{path}: not a valid manifest ({exc}); run it again") from None
    for name in need:
        if name not in files:
            raise RunFolderError(f"{folder}: {name} is not one of the files its run wrote ({MANIFEST})")
    for name, rec in files.items():
        p = folder / name
        if ".." in Path(name).parts or not p.is_file():
            raise RunFolderError(f"{folder}: {name} is listed in {MANIFEST} but missing: the folder is incomplete")
        if p.stat().st_size != rec.get("bytes") or _sha256(p) != rec.get("sha256"):
            raise RunFolderError(f"{folder}: {name} is not the file its run wrote (it changed after the run, "
                                 f"or comes from another run); run it again")
    return manifest


def _is_result_folder(p: Path) -> bool:
    """Empty, or written by equipoise (a manifest, or an older run's summary.json or report.html)."""
    try:
        entries = [e for e in p.iterdir() if not e.name.startswith(".")]
    except NotADirectoryError:
        return False
    names = {e.name for e in entries}
    return not entries or bool(names & {MANIFEST, "summary.json", "report.html"})


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    lock = out.parent / f".{out.name}.lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        try:
            if fcntl is not None:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunFolderBusyError(f"{out}: another run is writing this folder now (it holds {lock}); "
                                     f"wait for it to finish or write elsewhere") from None
        yield
    finally:
        os.close(fd)  # releases the lock; the lock file stays (removing it would race a waiting writer)


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


_AT_FDCWD, _RENAME_EXCHANGE = -100, 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directory entries atomically (Linux ``renameat2``); ``False`` where not available."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP if hasattr(errno, "ENOTSUP") else errno.EINVAL):
        return False
    raise OSError(err, os.strerror(err), str(b))


def check_out_path(out: str | Path) -> Path:
    """``out`` as a result folder path, or :class:`InputError` (empty, the current folder, a file, not ours)."""
    if str(out).strip() == "":
        raise InputError("the output folder must not be empty (it would be the current folder)")
    out = Path(out)
    if out.name in ("", ".", "..") or out.resolve() == Path.cwd().resolve():
        raise InputError(f"the output folder {str(out)!r} is the current folder or above it: name a folder "
                         f"of its own")
    if out.exists() and not out.is_dir():
        raise InputError(f"the output folder {out} exists and is not a folder")
    if out.is_dir() and not _is_result_folder(out):
        raise InputError(f"the output folder {out} exists and holds files that equipoise did not write; "
                         f"it is never replaced: choose another folder or empty it")
    return out


@contextlib.contextmanager
def run_folder(out: str | Path) -> Iterator[Path]:
    """Yield a fresh temporary folder for one run's files; swap it into place as ``out`` when complete.

    See the module's documentation.  If the body raises (or the process is
    killed), ``out`` is left as it was.
    """
    out = check_out_path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        if out.is_dir() and not _is_result_folder(out):  # again, under the lock
            raise InputError(f"the output folder {out} holds files that equipoise did not write")
        for stale in out.parent.glob(f".{out.name}.tmp-*"):  # leftovers of killed runs (we hold the lock)
            shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
        try:
            yield tmp
            write_manifest(tmp)
            os.chmod(tmp, 0o755)
            _fsync_dir(tmp)
            if out.is_dir() and _exchange(tmp, out):
                _fsync_dir(out.parent)
                shutil.rmtree(tmp, ignore_errors=True)  # now the previous run
            else:
                if out.is_dir():
                    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-old-", dir=out.parent))
                    os.rename(out, old / out.name)
                os.rename(tmp, out)
                _fsync_dir(out.parent)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
            for stale in out.parent.glob(f".{out.name}.tmp-old-*"):
                shutil.rmtree(stale, ignore_errors=True)


@contextlib.contextmanager
def amend_run_folder(folder: str | Path) -> Iterator[Path]:
    """Add or replace files of a complete result folder in place (``animate DIR``); re-write its manifest.

    The folder is locked and verified first, so a folder that was not complete
    is never blessed by a new manifest.
    """
    folder = Path(folder)
    with _locked(folder):
        verify_run_folder(folder)
        yield folder
        write_manifest(folder)
        _amend_enclosing(folder)


def _amend_enclosing(folder: Path) -> None:
    """Re-write the manifests of the result folders that hold ``folder`` (``demo``'s runs sit in one)."""
    inner = folder.resolve()
    for outer in inner.parents:
        rel = (inner / MANIFEST).relative_to(outer).as_posix()
        try:
            listed = rel in json.loads((outer / MANIFEST).read_text(encoding="utf-8")).get("files", {})
        except (OSError, ValueError, AttributeError):
            return
        if not listed:
            return
        write_manifest(outer)
