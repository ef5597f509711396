"""The command line: outputs on disk, and user errors without tracebacks."""

import json

import numpy as np
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.results import Trajectory

runner = CliRunner()


def test_cases_lists_builtins():
    r = runner.invoke(app, ["cases"])
    assert r.exit_code == 0
    for name in ("one-link", "one-link-smd", "two-link-smd"):
        assert name in r.stdout


def test_simulate_writes_results(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "two-link-smd", "--case", "horizontal", "--t-end", "0.5", "--out", str(out)])
    assert r.exit_code == 0, r.output
    tr = Trajectory.from_csv(out / "trajectory.csv")
    assert len(tr) == 501 and np.allclose(np.diff(tr.time), 1e-3)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success"
    assert summary["energy"]["max_rel_balance_error"] < 1e-8
    assert (out / "coordinates.png").stat().st_size > 1000


def test_user_errors_exit_2_without_traceback(tmp_path):
    """Each is reported as one message with status 2.  (CliRunner swallows tracebacks, so the
    check that no exception escaped is on ``r.exception``: only typer's own exit may end the run.)"""
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    for args in (["simulate", "no-such-case"], ["simulate", "two-link-smd", "--case", "sideways"],
                 ["simulate", "two-link-smd", "--dt", "0.3", "--t-end", "1"],
                 ["simulate", str(tmp_path / "missing.yaml")],
                 ["simulate", "one-link", "--t-end", "0.1", "--dt", "0.05", "--no-animation",
                  "--out", str(a_file / "run")],  # an output folder that cannot be made
                 ["study", "secondary", "one-link", "--dt", "0.05", "--t-end", "0.1", "--no-plots",
                  "--out", str(tmp_path / "study")]):  # no equipment to drive
        r = runner.invoke(app, args)
        assert r.exit_code == 2, (args, r.output)
        assert isinstance(r.exception, SystemExit), (args, r.exception)
        assert "error:" in r.output, (args, r.output)
