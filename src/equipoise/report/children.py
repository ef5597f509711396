"""Files of a run rendered in forked child processes, while the parent writes the others.

The figures and the animation need matplotlib (about 0.6 s of CPU to import)
and nothing the data files need: each renders in a child of its own,
forked once the run is in memory (no pickling of the system or the run),
so that the parent never imports matplotlib and the three proceed on
different cores.  A child's return value (paths) comes back through a pipe;
its error is raised in the parent, with its own type.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Callable


class Pending:
    """``fn()`` running in a forked child: :meth:`result` waits for its value; :meth:`cancel` ends the child."""

    def __init__(self, fn: Callable[[], object], *, name: str):
        import multiprocessing as mp

        self._fn, self._proc, self._recv = fn, None, None
        if "fork" not in mp.get_all_start_methods():  # no fork (Windows): it runs here, in result()
            return
        ctx = mp.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)

        def child():
            try:
                send.send((True, fn()))
            except BaseException as exc:  # the parent raises it
                try:
                    send.send((False, exc))
                except Exception:  # an exception that does not pickle: its text
                    send.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))

        self._proc = ctx.Process(target=child, name=name, daemon=True)
        self._proc.start()
        send.close()

    def result(self):
        """The child's value; its error raised here; without fork, or if the child died without a word, ``fn()``
        here."""
        if self._proc is None:
            return self._fn()
        try:
            ok, value = self._recv.recv()
        except EOFError:  # the child died without a word: render here
            self._proc.join()
            self._proc = None
            return self._fn()
        finally:
            self._recv.close()
        self._proc.join()
        self._proc = None
        if not ok:
            raise value
        return value

    __call__ = result

    def cancel(self) -> None:
        """End the child (the parent failed: its files are discarded with the folder)."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.join()
            self._recv.close()
            self._proc = None


class Warm:
    """A forked worker started before it is needed, that imports ``modules`` meanwhile, then runs the jobs it is
    sent (:meth:`submit`), one after the other.

    A command that will write figures starts one before it simulates, so that
    matplotlib's import overlaps the run.  A job is a picklable callable and
    its arguments (they cross a pipe); anything else is not sent
    (:meth:`submit` returns ``None``, and the caller forks at the point of use).
    """

    def __init__(self, modules: tuple[str, ...], *, name: str, context: dict | None = None):
        import multiprocessing as mp

        self._proc = self._conn = None
        self._lock_busy = False
        # objects the jobs may use that do not pickle (a System): the child has them from the fork
        self.context = dict(context or {})
        if "fork" not in mp.get_all_start_methods():
            return
        ctx = mp.get_context("fork")
        self._conn, theirs = ctx.Pipe(duplex=True)

        def serve():
            import importlib

            global _CONTEXT
            _CONTEXT = self.context
            self._conn.close()  # the parent's end, inherited
            for m in modules:
                importlib.import_module(m)
            while True:
                try:
                    job = theirs.recv()
                except EOFError:  # the parent is gone
                    return
                if job is None:  # the parent is done with us (explicit: another child may hold our pipe too)
                    return
                try:
                    fn, args = job
                    theirs.send((True, fn(*args)))
                except BaseException as exc:
                    try:
                        theirs.send((False, exc))
                    except Exception:
                        theirs.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))

        self._proc = ctx.Process(target=serve, name=name, daemon=True)
        self._proc.start()
        theirs.close()

    def submit(self, fn, *args) -> "Pending | None":
        """``fn(*args)`` in the worker: a :class:`Pending` whose ``result()`` waits for it; ``None`` when the
        worker is gone or busy, or the job does not pickle."""
        import pickle

        if self._proc is None or self._lock_busy or not self._proc.is_alive():
            return None
        try:
            payload = pickle.dumps((fn, args))
        except Exception:
            return None
        self._conn.send_bytes(payload)
        self._lock_busy = True
        return _Submitted(self, fn, args)

    def close(self) -> None:
        if self._proc is not None:
            try:
                self._conn.send(None)
            except OSError:  # the worker is gone already
                pass
            self._conn.close()
            self._proc.join(timeout=5)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
            self._proc = None

    def kill(self) -> None:
        """End the worker now, whatever it is doing."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.join()
            self._conn.close()
            self._proc = None


class _Submitted(Pending):
    """A job sent to a :class:`Warm` worker."""

    def __init__(self, warm: Warm, fn, args):
        self._warm, self._fn, self._args = warm, fn, args
        self._proc, self._recv = None, None

    def result(self):
        warm = self._warm
        if warm is None:
            raise RuntimeError("result() was already taken")
        self._warm = None
        try:
            ok, value = warm._conn.recv()
        except EOFError:  # the worker died without a word: run here
            warm._proc.join()
            warm._proc = None
            return self._fn(*self._args)
        finally:
            warm._lock_busy = False
        if not ok:
            raise value
        return value

    __call__ = result

    def cancel(self) -> None:
        """End the worker (the parent failed; the job's files go with the folder)."""
        if self._warm is not None and self._warm._proc is not None:
            self._warm._proc.kill()
            self._warm._proc.join()
            self._warm._proc = None
        self._warm = None


_CONTEXT: dict = {}  # in a Warm worker: its context
_WARM: dict[str, Warm] = {}
_MATPLOTLIB = ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg", "equipoise.report.plots")


def context() -> dict:
    """In a :class:`Warm` worker, the objects it was started with."""
    return _CONTEXT


def warm_figures(*, system=None) -> None:
    """Start this process's figure worker now, and with ``system`` (the run's, to be animated) an animation worker:
    matplotlib imports in them while this process simulates.  For commands that will write a run's files."""
    if "figures" not in _WARM or _WARM["figures"]._proc is None:
        _WARM["figures"] = Warm(_MATPLOTLIB, name="equipoise-figures")
    if system is not None:
        old = _WARM.get("animation")
        if old is None or old._proc is None or old.context.get("system") is not system:
            if old is not None:
                old.close()
            _WARM["animation"] = Warm((*_MATPLOTLIB, "equipoise.report.animation"), name="equipoise-animation",
                                      context={"system": system})


def figures_job(fn, *args) -> Pending:
    """``fn(*args)`` (writing figures) in the warm worker when there is one free and the job pickles, else in a
    child forked now."""
    warm = _WARM.get("figures")
    sent = warm.submit(fn, *args) if warm is not None else None
    return sent if sent is not None else Pending(lambda: fn(*args), name="equipoise-figures")


def animation_job(system, traj, path, options: dict) -> Pending:
    """:func:`~equipoise.report.animation.animate` of ``system`` in the animation worker started with this very
    ``system``, else in a child forked now."""
    warm = _WARM.get("animation")
    sent = (warm.submit(_animate_in_worker, traj, path, options)
            if warm is not None and warm.context.get("system") is system else None)
    if sent is not None:
        return sent

    def here():
        from equipoise.report.animation import animate

        return animate(system, traj, path, **options)

    return Pending(here, name="equipoise-animation")


def _animate_in_worker(traj, path, options: dict):
    from equipoise.report.animation import animate

    return animate(context()["system"], traj, path, **options)


def close_warm(*, now: bool = False) -> None:
    """End this process's warm workers (``now``: without waiting for what they are doing)."""
    for w in _WARM.values():
        w.kill() if now else w.close()
    _WARM.clear()


@contextmanager
def warm_workers(*, system=None):
    """:func:`warm_figures` for the block, the workers ended after it (a later run, or a test, forks its own);
    if the block fails, at once (an error is not kept waiting for matplotlib's import)."""
    warm_figures(system=system)
    try:
        yield
    except BaseException:
        close_warm(now=True)
        raise
    close_warm()
