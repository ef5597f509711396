"""Independent starts of a prediction solved side by side, one forked process per core.

The starts of a prediction (the coarse exploration's guesses, the refined
minima, the perturbed starts) share nothing but the NLP, which the parent
builds once.  :func:`run_all` forks worker processes *after* that build, so
each inherits the solvers as they are (nothing is pickled but the answers:
:class:`~equipoise.prediction.solve.RawSolution` objects or the errors) and
solves whole starts, in the order given, on the cores this process may use
that other processes leave idle.

IPOPT is deterministic, so a start gives bit for bit the same solution in a
worker as in the parent; only the wall time changes.  A worker that dies has
its job run again in the parent; an interrupted parent kills its workers, and
workers die with a parent that is killed (``PR_SET_PDEATHSIG`` on Linux).  Where ``fork`` is not
available (Windows), a single job or worker is asked for, or this process
is itself a pool's daemonic worker, the jobs run here, one after the other.  The CPU time the workers spend is theirs, not
the parent's: ``time.process_time`` in the parent does not count it;
``resource.getrusage(RUSAGE_CHILDREN)`` does once they have ended (every
call here ends its workers before returning).
"""

from __future__ import annotations

import os
import time
from typing import Callable, Sequence

from equipoise.errors import CouplingError, SolverFailedError

EXPECTED = (SolverFailedError, CouplingError)
_JOBS: Sequence[Callable] = ()  # the jobs of the running call, inherited by its forked workers
_WORKER = False  # True in a worker of run_all's pool


def cores() -> int:
    """How many cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def others_running() -> float:
    """How many other processes want a core: the lesser of the 1-minute load average and the
    running count now (``/proc/loadavg``), each less this process.

    The average lags (it still counts workers that ended a minute ago), the
    count is a snapshot (it counts a process that runs for a moment); each
    corrects the other's error on the side that matters here.
    """
    seen = []
    try:
        seen.append(os.getloadavg()[0] - 1.0)
    except (AttributeError, OSError):
        pass
    try:
        with open("/proc/loadavg") as fh:
            seen.append(float(fh.read().split()[3].split("/")[0]) - 1.0)
    except (OSError, IndexError, ValueError):
        pass
    return max(0.0, min(seen)) if seen else 0.0


def idle_cores() -> int:
    """The cores other processes leave idle (at least 1).

    On a machine already busy a second worker gets no core of its own: it
    would add the cost of forking and change no wall time.
    """
    return max(1, min(cores(), int(round(cores() - others_running()))))


def _run(i: int):
    """One job, timed: ``(result or expected error, wall time s)``."""
    t0 = time.perf_counter()
    try:
        out = _JOBS[i]()
    except EXPECTED as exc:
        out = exc
    return out, time.perf_counter() - t0


def _in_worker(parent: int) -> None:
    """A worker's set-up: it solves its own jobs, and dies with its parent, however that ends (a SIGTERM or
    SIGKILL runs no clean-up in the parent)."""
    global _WORKER
    _WORKER = True
    try:
        import ctypes
        import signal

        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG (Linux)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)


def run_all(jobs: Sequence[Callable], workers: int | None = None) -> list[tuple[object, float]]:
    """``[(result or SolverFailedError/CouplingError, wall time s)]`` of every job, in order.

    ``workers``: how many processes at most (``None``: the idle cores,
    :func:`idle_cores`); the jobs are taken one at a time by whichever worker
    is free.  Any other exception of a job propagates.  A job whose worker
    dies (killed, out of memory) is run again here, where its error, if any,
    surfaces as it would without the workers; if this process is interrupted
    its workers are killed and reaped, so none outlives the call.
    """
    global _JOBS
    import multiprocessing as mp
    import sys

    n = min(len(jobs), idle_cores() if workers is None else int(workers))
    _JOBS = jobs
    try:
        # a pool's worker (ours, or a daemonic multiprocessing one) solves its own jobs
        if n <= 1 or _WORKER or "fork" not in mp.get_all_start_methods() or mp.current_process().daemon:
            return [_run(i) for i in range(len(jobs))]
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        for stream in (sys.stdout, sys.stderr):  # a forked child must not flush the parent's buffers again
            stream.flush()
        out: list = [None] * len(jobs)
        pool = ProcessPoolExecutor(n, mp_context=mp.get_context("fork"), initializer=_in_worker,
                                   initargs=(os.getpid(),))
        try:
            futures = [pool.submit(_run, i) for i in range(len(jobs))]
            for i, f in enumerate(futures):
                try:
                    out[i] = f.result()
                except BrokenProcessPool:  # a worker died: this job (and any left) runs here below
                    pass
        except BaseException:
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.kill()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return [o if o is not None else _run(i) for i, o in enumerate(out)]
    finally:
        _JOBS = ()
