"""Memory budgets: refuse a run that cannot fit before allocating it, with the figure.

A horizon of ``9·10⁷`` fixed steps, or a prediction grid of ``10⁹``
intervals, is a valid request on paper, and without a check it ends in
``MemoryError`` (or the kernel's OOM killer) minutes later, after much of
the machine's memory was taken.  :func:`check_memory` compares an estimate,
made by the caller from the sizes it is about to allocate, with the memory
available now.
"""

from __future__ import annotations

import os

from equipoise.errors import TooLargeError


def available_memory() -> float:
    """Bytes available to a new allocation now (``MemAvailable``; total physical memory where unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def _gib(x: float) -> str:
    return f"{x / 2**30:.3g} GiB"


SMALL_REQUEST = 64 * 2**20


def check_memory(needed_bytes: float, what: str, *, hint: str) -> None:
    """Raise :class:`TooLargeError` if ``needed_bytes`` exceeds the memory available now.

    ``what`` says what would be allocated, ``hint`` how to make it smaller.  A request of at most
    :data:`SMALL_REQUEST` bytes is not checked: reading ``/proc/meminfo`` would cost a short run more than
    its steps, and the check exists for horizons that cannot fit at all.
    """
    if needed_bytes <= SMALL_REQUEST:
        return
    avail = available_memory()
    if needed_bytes > avail:
        raise TooLargeError(f"{what} needs about {_gib(needed_bytes)} of memory, more than the "
                            f"{_gib(avail)} available: {hint}", needed_bytes=needed_bytes, available_bytes=avail)
