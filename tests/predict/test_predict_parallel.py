"""Starts solved side by side in forked workers give the answer of one process, start by start.

The reference is the same call with ``SolverOptions(workers=1)`` (every start
solved in this process); IPOPT is deterministic, so the two must agree bit
for bit: objective, decision vector, and every start's report (labels,
objectives, iterations) in the coarse exploration and on the user's grid.
A failed start in a worker comes back as the same ``SolverFailedError``.
"""

import os
import pickle

import numpy as np
import pytest

from equipoise.errors import InputError, SolverFailedError
from equipoise.prediction import HermiteSimpson, SolverOptions, predict
from equipoise.prediction.parallel import run_all
from equipoise.prediction.tasks import lift_problem


def _starts(r):
    fine = [(s.label, s.status, s.objective, s.iterations) for s in r.starts]
    coarse = [(s["label"], s["status"], s["objective"], s["iterations"]) for s in (r.exploration or {})["starts"]]
    return fine, coarse


def test_workers_give_the_single_process_answer():
    problem = lift_problem()
    kw = dict(transcription=HermiteSimpson(60), starts=3)
    one = predict(problem, solver=SolverOptions(workers=1), **kw)
    two = predict(problem, solver=SolverOptions(workers=2), **kw)
    assert len(one.starts) == 4 and len(one.exploration["starts"]) == 4  # 2 refined + 2 perturbed; 4 coarse
    assert np.array_equal(one.w, two.w) and one.objective == two.objective
    assert _starts(one) == _starts(two)


def test_run_all_uses_other_processes_and_keeps_the_order():
    out = run_all([lambda k=k: (k, os.getpid()) for k in range(4)], 2)
    assert [k for (k, _), _ in out] == [0, 1, 2, 3]
    assert os.getpid() not in {pid for (_, pid), _ in out}
    assert all(wall >= 0 for _, wall in out)


def test_a_failed_start_in_a_worker_is_its_error():
    def fails():
        raise SolverFailedError("Maximum_Iterations_Exceeded", {"iter_count": 3}, where="coarse", solver="FATROP")

    (err, _), (ok, _) = run_all([fails, lambda: 1.0], 2)
    assert ok == 1.0 and isinstance(err, SolverFailedError)
    assert (err.return_status, err.stats, err.solver, str(err)) == (
        "Maximum_Iterations_Exceeded", {"iter_count": 3}, "FATROP",
        "coarse: FATROP ended with 'Maximum_Iterations_Exceeded' after 3 iterations")
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) and again.where == "coarse"


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_workers_must_be_a_positive_integer(workers):
    with pytest.raises(InputError, match="workers"):
        SolverOptions(workers=workers)


def test_default_workers_leave_busy_cores_alone(monkeypatch):
    from equipoise.prediction import parallel

    monkeypatch.setattr(parallel, "cores", lambda: 2)
    monkeypatch.setattr(parallel, "others_running", lambda: 0.0)
    assert parallel.idle_cores() == 2
    monkeypatch.setattr(parallel, "others_running", lambda: 5.0)
    assert parallel.idle_cores() == 1
    out = run_all([os.getpid, os.getpid], None)  # busy: solved here
    assert [pid for pid, _ in out] == [os.getpid()] * 2


def _pids_in_daemon(_):
    return [pid for pid, _ in run_all([os.getpid, os.getpid], 2)], os.getpid()


def test_a_pool_worker_solves_its_starts_itself():
    import multiprocessing as mp

    with mp.get_context("fork").Pool(1) as pool:
        pids, worker = pool.map(_pids_in_daemon, [0])[0]
    assert pids == [worker, worker]


def test_an_iteration_callback_runs_in_this_process_only(monkeypatch):
    """Exploring on the user's own grid (30 intervals or fewer) with a callback: every start runs here, where
    the callback (the CLI's progress display) lives."""
    from equipoise.prediction import parallel

    monkeypatch.setattr(parallel, "idle_cores", lambda: 2)
    pids = set()
    predict(lift_problem(), transcription=HermiteSimpson(10), solver=SolverOptions(workers=2),
            on_iteration=lambda *a: pids.add(os.getpid()))
    assert pids == {os.getpid()}
