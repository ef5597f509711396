"""Run folders are one unit: never a mix of two runs that a reader accepts.

Killed writers (SIGKILL at seeded random moments), concurrent writers on one ``--out``, tampered
files, stale files of earlier runs in a report, and ``--out`` values that would write into a
folder that is not ours.
"""

from __future__ import annotations

import fcntl
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.errors import InputError
from equipoise.report.rundir import load_run, read_summary
from equipoise.results.runfolder import (MANIFEST, RunFolderBusyError, RunFolderError, run_folder,
                                         verify_run_folder)

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _cli(*args) -> list[str]:
    return [sys.executable, "-m", "equipoise", *args]


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _consistent_or_refused(out: Path) -> str:
    """``'accepted'`` if every reader accepts ``out`` and it holds one run, ``'refused'`` if every reader refuses."""
    try:
        traj = load_run(out)
        summary = read_summary(out)
    except (RunFolderError, FileNotFoundError):
        return "refused"
    files = verify_run_folder(out)["files"]
    t_end = summary["options"]["t_end"]
    assert traj.time[-1] == pytest.approx(t_end) and summary["options"] == traj.meta["options"]
    csv = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    assert csv.shape[0] == len(traj)  # the CSV is the same run as the HDF5 file and the summary
    assert sorted(files) == sorted(p.name for p in out.iterdir() if p.name != MANIFEST)
    return "accepted"


# --- the helper itself ----------------------------------------------------------------------------------
def test_run_folder_replaces_the_previous_run_whole(tmp_path):
    out = tmp_path / "run"
    with run_folder(out) as tmp:
        (tmp / "a.csv").write_text("1\n")
        (tmp / "old.png").write_bytes(b"png")
    assert verify_run_folder(out)["files"].keys() == {"a.csv", "old.png"}
    with run_folder(out) as tmp:
        (tmp / "a.csv").write_text("2\n")
    assert sorted(p.name for p in out.iterdir()) == ["a.csv", MANIFEST]  # old.png is not carried over
    assert (out / "a.csv").read_text() == "2\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".") and "tmp" in p.name] == []


def test_a_failed_run_leaves_the_previous_folder_untouched(tmp_path):
    out = tmp_path / "run"
    with run_folder(out) as tmp:
        (tmp / "a.csv").write_text("1\n")
    with pytest.raises(ZeroDivisionError):
        with run_folder(out) as tmp:
            (tmp / "a.csv").write_text("2\n")
            1 / 0
    assert (out / "a.csv").read_text() == "1\n"
    verify_run_folder(out)


def test_readers_refuse_a_changed_extra_or_missing_file(tmp_path):
    out = tmp_path / "run"
    with run_folder(out) as tmp:
        (tmp / "summary.json").write_text("{}")
        (tmp / "b.csv").write_text("x\n")
    (out / "b.csv").write_text("y\n")  # another run's file
    with pytest.raises(RunFolderError, match="b.csv is not the file its run wrote"):
        verify_run_folder(out)
    (out / "b.csv").unlink()
    with pytest.raises(RunFolderError, match="missing"):
        verify_run_folder(out)
    (out / MANIFEST).unlink()
    with pytest.raises(RunFolderError, match="no manifest.json"):
        read_summary(out)


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path):
    out = tmp_path / "run"
    with run_folder(out):
        with pytest.raises(RunFolderBusyError, match="another run is writing"):
            with run_folder(out):
                pass


@pytest.mark.parametrize("bad", ["", ".", "..", "file"])
def test_out_that_is_not_a_folder_of_its_own_is_refused(tmp_path, monkeypatch, bad):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("mine")
    with pytest.raises(InputError):
        with run_folder(bad):
            pass


def test_a_folder_of_the_users_own_files_is_never_replaced(tmp_path):
    mine = tmp_path / "src"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    r = runner.invoke(app, ["simulate", "one-link", "--t-end", "0.01", "--no-animation", "--out", str(mine)])
    assert r.exit_code == 2 and "did not write" in r.output
    assert (mine / "thesis.tex").read_text() == "precious"


def test_empty_out_is_refused_by_the_cli(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["simulate", "one-link", "--t-end", "0.01", "--no-animation", "--out", ""])
    assert r.exit_code == 2 and ("must not be empty" in r.output or "current folder" in r.output)
    assert list(tmp_path.iterdir()) == []


def test_cli_second_writer_exits_2(tmp_path):
    out = tmp_path / "run"
    fd = os.open(tmp_path / ".run.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        r = runner.invoke(app, ["simulate", "one-link", "--t-end", "0.01", "--no-animation", "--out", str(out)])
    finally:
        os.close(fd)
    assert r.exit_code == 2 and "another run is writing" in r.output
    assert not out.exists()


def test_a_study_report_embeds_only_its_own_figures(tmp_path):
    out = tmp_path / "study"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "convergence.png").write_bytes(b"\x89PNG stale figure of another study")
    r = runner.invoke(app, ["study", "primary", "one-link-smd", "--dt", "0.01", "--t-end", "0.05", "--no-plots",
                            "--solver", "rk4", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert not (out / "convergence.png").exists()
    assert "convergence.png" not in (out / "report.html").read_text()
    verify_run_folder(out)


# --- killed and concurrent writers, for real -------------------------------------------------------------
@pytest.mark.slow
def test_sigkill_during_simulate_never_leaves_a_mixed_folder(tmp_path):
    out = tmp_path / "run"
    first = subprocess.run(_cli("simulate", "one-link-smd", "--t-end", "0.2", "--out", str(out), "--no-animation"),
                           env=_env(), capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert _consistent_or_refused(out) == "accepted"
    rng = random.Random(7)
    t0 = time.monotonic()
    full = subprocess.run(_cli("simulate", "one-link-smd", "--t-end", "0.3", "--out", str(out), "--animation"),
                          env=_env(), capture_output=True, text=True, timeout=300)
    duration = time.monotonic() - t0
    assert full.returncode == 0, full.stderr
    outcomes = []
    for k in range(4):
        t_end = ("0.2", "0.3")[k % 2]
        p = subprocess.Popen(_cli("simulate", "one-link-smd", "--t-end", t_end, "--out", str(out), "--animation"),
                             env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.4, 1.0) * duration)  # most of a run is start-up; the end is the writing
        p.send_signal(signal.SIGKILL)
        p.wait()
        outcomes.append(_consistent_or_refused(out))
        assert not any(n.name.startswith(".") for n in out.iterdir())  # no .animation.*.tmp.gif inside
    # the previous run stays readable until a new one replaces it whole
    assert outcomes.count("accepted") == len(outcomes)


@pytest.mark.slow
def test_concurrent_writers_one_folder_one_run(tmp_path):
    out = tmp_path / "run"
    procs = [subprocess.Popen(_cli("simulate", "one-link-smd", "--t-end", t, "--out", str(out), "--no-animation"),
                              env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for t in ("0.2", "0.3", "0.25")]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for rc, err in results:
        assert rc in (0, 2) and "Traceback" not in err, err
        assert rc == 0 or "another run is writing" in err.replace("\n", " ")
    assert any(rc == 0 for rc, _ in results)
    assert _consistent_or_refused(out) == "accepted"


def test_amending_a_run_inside_a_folder_keeps_the_enclosing_manifest_true(tmp_path):
    from equipoise.results.runfolder import amend_run_folder, write_manifest

    out = tmp_path / "demo"
    with run_folder(out) as tmp:
        (tmp / "a").mkdir()
        (tmp / "a" / "x.csv").write_text("1\n")
        write_manifest(tmp / "a")
    with amend_run_folder(out / "a") as run:
        (run / "animation.gif").write_bytes(b"GIF89a")
    assert "animation.gif" in verify_run_folder(out / "a")["files"]
    assert "a/animation.gif" in verify_run_folder(out)["files"]
