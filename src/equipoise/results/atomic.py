"""Atomic file writes: a temporary file in the same folder, then ``os.replace``.

An interrupted run never leaves a truncated file under the final name: the
data goes to a hidden temporary file beside the target, is flushed and
``fsync``-ed, and only then renamed over the final name (``os.replace`` is
atomic on POSIX and Windows within one file system).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); rename it over ``path`` on success.

    For writers that insist on a file name (HDF5, animation encoders).  If the
    body raises, the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp_path, 0o644)
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_path)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_many(files) -> None:
    """Write many small files atomically with one flush to disk for all of them.

    ``files`` is a sequence of ``(path, bytes)``.  Each goes to a hidden
    temporary file beside its target; one ``os.sync`` then makes every one
    durable before any is renamed into place, so a final name always holds
    complete data, at the cost of one flush instead of one ``fsync`` per file
    (about 4 ms each here: the bound on writing thousands of sweep records).
    """
    files = [(Path(p), bytes(data)) for p, data in files]
    if len(files) == 1:
        atomic_write_bytes(*files[0])
        return
    temps = []
    try:
        for path, data in files:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
            temps.append(Path(tmp))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp, 0o644)
        os.sync()
        for (path, _), tmp in zip(files, temps):
            os.replace(tmp, path)
    except BaseException:
        for tmp in temps:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
