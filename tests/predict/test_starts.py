"""Several starts of one NLP: forked side by side they give what one after another gives; errors surface typed;
no child outlives the call."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from equipoise.errors import SolverFailedError
from equipoise.prediction import starts as S
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.parallel import cores, run_all
from equipoise.prediction.human_tasks import (LIFT_SOLVER, box_lift_problem, lift_system, predict_lift,
                                              strategy_guess)
from equipoise.prediction.solve import SolverOptions

needs_fork = pytest.mark.skipif(not hasattr(os, "fork") or cores() < 2 or not os.path.isdir("/proc"),
                                reason="needs os.fork, two cores, /proc")


def _children() -> set[int]:
    """This process's children, running or not yet reaped (from /proc)."""
    me, out = os.getpid(), set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == me:
                        out.add(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return out


@pytest.fixture(autouse=True)
def _no_children_left():
    before = _children()
    yield
    assert _children() <= before


@pytest.fixture(scope="module")
def lift8():
    pr = box_lift_problem(lift_system(equipment="none"))
    return pr, {s: strategy_guess(pr, s) for s in ("squat", "stoop")}


@pytest.fixture
def idle(monkeypatch):
    """Both cores idle, as a busy test machine's are not: the starts then really run in workers."""
    from equipoise.prediction import parallel

    monkeypatch.setattr(parallel, "idle_cores", lambda: 2)


@needs_fork
def test_forked_starts_equal_the_serial_ones(lift8, idle):
    pr, guesses = lift8
    kw = dict(transcription=HermiteSimpson(8), solver=LIFT_SOLVER)
    par = S.solve_starts(pr, guesses, parallel=True, **kw)
    ser = S.solve_starts(pr, guesses, parallel=False, **kw)
    for k in guesses:  # the same IPOPT from the same start, in another process: the same iterates
        assert par[k].iterations == ser[k].iterations
        assert np.max(np.abs(par[k].w - ser[k].w)) <= 1e-9 * np.max(np.abs(ser[k].w))
    assert [s.label for s in par["squat"].starts] == ["squat", "stoop"]
    assert sum(s.best for s in par["squat"].starts) == 1
    assert par["squat"].minima[0].objective == min(r.objective for r in par.values())


@needs_fork
def test_a_failed_start_in_a_child_is_the_typed_error(lift8, idle):
    pr, guesses = lift8
    kw = dict(transcription=HermiteSimpson(8), solver=SolverOptions(max_iter=2))
    par = S.solve_starts(pr, guesses, parallel=True, **kw)
    ser = S.solve_starts(pr, guesses, parallel=False, **kw)
    for k in guesses:
        assert isinstance(par[k], SolverFailedError) and par[k].return_status == ser[k].return_status
        assert par[k].stats["iter_count"] == 2 and str(par[k]) == str(ser[k])
    with pytest.raises(SolverFailedError, match="Maximum_Iterations"):
        predict_lift(pr, transcription=HermiteSimpson(8), solver=SolverOptions(max_iter=2))


@needs_fork
def test_a_worker_that_dies_has_its_job_run_here_and_errors_surface_typed():
    parent = os.getpid()

    def killed():
        if os.getpid() != parent:
            os.kill(os.getpid(), signal.SIGKILL)
        return "KILLED"

    out = run_all([lambda: "A", killed, lambda: "C"], 2)
    assert [v for v, _ in out] == ["A", "KILLED", "C"]

    def broken():
        raise ValueError("a genuine error")

    with pytest.raises(ValueError, match="genuine"):  # raised here, as without the workers
        run_all([lambda: 1, broken], 2)


@needs_fork
def test_an_interrupted_parent_kills_and_reaps_its_workers():
    def stuck():
        signal.pause()  # a worker that would never finish

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.5)
        with pytest.raises(KeyboardInterrupt):
            run_all([stuck, stuck], 2)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@needs_fork
def test_workers_die_with_a_terminated_parent(tmp_path):
    """SIGTERM runs no clean-up in the parent: the workers must still not outlive it."""
    import subprocess
    import sys
    import time

    code = f"""
import os, time
from equipoise.prediction.parallel import run_all
def job():
    open(os.path.join({str(tmp_path)!r}, str(os.getpid())), "w").close()
    time.sleep(60)
run_all([job, job], 2)
"""
    proc = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.monotonic() + 60
        while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        pids = [int(p.name) for p in tmp_path.iterdir()]
        assert len(pids) == 2
        proc.terminate()
        proc.wait(timeout=30)
        deadline = time.monotonic() + 5
        while any(os.path.exists(f"/proc/{p}") for p in pids) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(os.path.exists(f"/proc/{p}") for p in pids)
    finally:
        proc.kill()
        proc.wait()
