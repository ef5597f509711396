"""Files rendered in child processes: values and errors come back to the parent; a failed figure leaves no run."""

import math

import pytest

from equipoise.report.children import Pending, Warm
from equipoise.report.rundir import write_run

from results_runs import short_run


def _boom():
    raise KeyError("from the child")


def test_a_pending_child_returns_its_value_and_raises_its_error():
    assert Pending(lambda: [1, 2], name="t").result() == [1, 2]
    with pytest.raises(KeyError, match="from the child"):
        Pending(_boom, name="t").result()


def test_a_warm_worker_runs_picklable_jobs_in_turn_and_refuses_the_rest():
    w = Warm(("json",), name="t")
    try:
        assert w.submit(math.sqrt, 16.0).result() == 4.0
        bad = w.submit(_boom)
        assert w.submit(math.sqrt, 1.0) is None  # busy: the caller forks instead
        with pytest.raises(KeyError, match="from the child"):
            bad.result()
        assert w.submit(lambda: 1) is None  # a closure does not pickle
        assert w.submit(math.floor, 2.5).result() == 2
    finally:
        w.close()


def test_a_figure_that_fails_in_its_child_fails_the_run_and_leaves_no_folder(tmp_path, monkeypatch):
    import equipoise.report.plots as plots

    def broken(traj, **kw):
        raise ValueError("no figure today")

    monkeypatch.setattr(plots, "plot_coordinates", broken)
    case, tr = short_run("two-link-smd", t_end=0.1)
    with pytest.raises(ValueError, match="no figure today"):
        write_run(tr, tmp_path / "run", system=case.system, animation=False)
    assert not (tmp_path / "run").exists()


def test_warm_workers_render_the_run_with_the_same_bytes(tmp_path, monkeypatch):
    """With the workers warmed (as the commands do before they simulate), the figures and the GIF come from them
    (no child is forked at the point of use), and the GIF is the one animate() writes here."""
    from equipoise.report import children
    from equipoise.report.animation import animate

    case, tr = short_run("two-link-smd", t_end=0.2)
    with children.warm_workers(system=case.system):
        def no_fork(self, *a, **k):
            raise AssertionError("a child was forked at the point of use")

        monkeypatch.setattr(children.Pending, "__init__", no_fork)
        files = write_run(tr, tmp_path / "run", system=case.system, title="t")
        monkeypatch.undo()
        assert files["coordinates_png"].stat().st_size > 0
        here = animate(case.system, tr, tmp_path / "here.gif", title="t")
        assert files["animation"].read_bytes() == here.read_bytes()
    assert not children._WARM  # ended with the block


def test_a_warm_worker_ends_when_asked_though_a_later_child_holds_its_pipe():
    """A worker forked after another inherits the first one's pipe: the first must still stop on close (and exit
    cleanly), not wait for an end of file that the second child's copy keeps away."""
    first = Warm(("json",), name="t1")
    second = Warm(("json",), name="t2")
    try:
        proc = first._proc
        first.close()
        assert proc.exitcode == 0
    finally:
        second.close()


def test_a_failing_block_ends_its_warm_workers_at_once():
    """An error inside ``warm_workers`` (a bad input found while simulating) is not kept waiting for the workers."""
    from equipoise.report import children

    with pytest.raises(KeyError, match="bad input"):
        with children.warm_workers():
            proc = children._WARM["figures"]._proc
            raise KeyError("bad input")
    assert proc.exitcode is not None and not children._WARM
