"""Where the tasks of a sweep run: one small ``concurrent.futures``-style seam over real engines.

* :class:`LocalProcesses`: the standard library's process pool (``spawn``),
  every core by default; no set-up.
* :class:`DaskExecutor`: Dask distributed, on a ``LocalCluster`` it starts
  (``local_workers=N``) or on a running cluster it joins
  (``scheduler="tcp://HOST:PORT"``; start one with ``dask scheduler`` and
  ``dask worker tcp://HOST:PORT --nworkers N --nthreads 1`` on each machine).
  A worker that dies is replaced by its nanny and its tasks are rerun
  elsewhere; the sweep writes each variant's file once, by its key, so a
  rerun task can neither lose nor duplicate a result.

Both take ``submit(fn, *args) -> future`` and ``as_completed(futures)``;
futures answer ``result()``.  Tasks are functions of plain data
(:func:`equipoise.sweeps.variants.run_chunk`).
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from equipoise.errors import InputError, PeerUnavailableError


class LocalProcesses:
    """A process pool on this machine (``workers``: default every core)."""

    def __init__(self, workers: int | None = None):
        n = (os.cpu_count() or 1) if workers is None else int(workers)
        if n < 1:
            raise InputError(f"workers must be >= 1, got {workers}")
        self.workers = n
        self._pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"))
        self.description = f"local processes ({n} worker{'s' if n != 1 else ''})"

    def submit(self, fn, *args):
        return self._pool.submit(fn, *args)

    def as_completed(self, futures):
        return as_completed(futures)

    def shutdown(self, *, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class DaskExecutor:
    """Dask distributed: a ``LocalCluster`` of ``local_workers`` processes, or the cluster at ``scheduler``."""

    def __init__(self, *, local_workers: int | None = None, scheduler: str | None = None):
        if (local_workers is None) == (scheduler is None):
            raise InputError("give either local_workers (a LocalCluster) or scheduler (tcp://HOST:PORT)")
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise PeerUnavailableError("Dask is not installed: pip install -e '.[sweep]' "
                                       "(dask[distributed], pyarrow)") from None
        self._cluster = None
        if scheduler is not None:
            self._client = Client(scheduler, timeout="10s")
            self.description = f"dask cluster at {scheduler}"
        else:
            n = int(local_workers)
            if n < 1:
                raise InputError(f"local_workers must be >= 1, got {local_workers}")
            # one thread per worker process: CasADi's generated code is not shared between threads of a task
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            self._client = Client(self._cluster)
            self.description = f"dask LocalCluster ({n} worker{'s' if n != 1 else ''})"
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))

    @property
    def client(self):
        return self._client

    def submit(self, fn, *args):
        return self._client.submit(fn, *args, pure=False)

    def as_completed(self, futures):
        from distributed import as_completed as dask_as_completed

        return dask_as_completed(futures)

    def shutdown(self, *, cancel: bool = False) -> None:
        try:
            self._client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()
