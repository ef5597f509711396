"""``states.sto``: columns named by OpenSim state paths, Moco's header; read back here and, when present, by OpenSim."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from equipoise.results import Trajectory
from equipoise.results.opensim import parse_storage
from equipoise.results.opensim_states import coordinate_path, write_states_sto

CHECK = Path(__file__).with_name("opensim_states_check.py")


def _traj(n=7):
    t = np.linspace(0.0, 0.6, n)
    cols = {"theta1": np.sin(3 * t) - 0.7, "theta1_dot": 3 * np.cos(3 * t), "theta1_ddot": -9 * np.sin(3 * t),
            "smd.r": 0.01 * t**2, "smd.r_dot": 0.02 * t, "smd.r_ddot": 0.02 + 0 * t, "smd.Fx": t}
    units = {"theta1": "rad", "theta1_dot": "rad/s", "smd.r": "m", "smd.r_dot": "m/s"}
    return Trajectory(t, cols, units, meta={"model": "arm", "coordinates": ["theta1", "smd.r"]})


def test_paths():
    assert coordinate_path("theta1") == "/jointset/theta1/theta1"
    assert coordinate_path("smd.r") == "/jointset/smd/r"


def test_states_file_has_state_paths_moco_header_and_exact_values(tmp_path):
    traj = _traj()
    st = parse_storage(write_states_sto(traj, tmp_path / "states.sto"))
    assert st.labels == ["time", "/jointset/theta1/theta1/value", "/jointset/theta1/theta1/speed",
                         "/jointset/smd/r/value", "/jointset/smd/r/speed"]
    h = st.header
    assert h["inDegrees"] == "no" and h["DataType"] == "double" and h["version"] == "3"
    counts = {k: int(h[k]) for k in ("num_states", "num_controls", "num_multipliers", "num_derivatives",
                                     "num_slacks", "num_parameters")}
    assert counts["num_states"] == 4 and sum(counts.values()) == len(st.labels) - 1  # Moco's check
    for j, name in enumerate(["theta1", "theta1_dot", "smd.r", "smd.r_dot"], start=1):
        assert np.array_equal(st.table[:, j], traj[name])  # radians, bit for bit
    assert np.array_equal(st.table[:, 0], traj.time)


def test_refuses_missing_rates_and_nonfinite(tmp_path):
    traj = _traj()
    with pytest.raises(KeyError, match="smd.r_dot"):
        write_states_sto(traj.select(["theta1", "theta1_dot", "smd.r"]), tmp_path / "s.sto",
                         coordinates=["theta1", "smd.r"])
    bad = Trajectory(traj.time, {**traj.columns, "theta1": np.full(traj.time.size, np.nan)}, traj.units, traj.meta)
    with pytest.raises(ValueError, match="non-finite"):
        write_states_sto(bad, tmp_path / "s.sto")


def test_run_folder_writes_states_sto(tmp_path):
    from equipoise.report.rundir import write_run
    from equipoise.results.runfolder import verify_run_folder

    files = write_run(_traj(), tmp_path / "run", animation=False)
    assert files["states_sto"].name == "states.sto"
    verify_run_folder(tmp_path / "run")  # listed in the manifest
    assert "states.sto" in json.loads((tmp_path / "run" / "summary.json").read_text())["files"]


def test_opensim_reads_states_with_speeds(tmp_path):
    # opensim is an optional extra (a ~220 MB wheel), not part of `make test`: skipped, not failed, without it
    if importlib.util.find_spec("opensim") is None:
        pytest.skip("opensim is not installed (pip install opensim): OpenSim's reading of states.sto not checked")
    traj = _traj()
    path = write_states_sto(traj, tmp_path / "states.sto")
    coords = [["theta1", "theta1", "hinge"], ["smd", "r", "slider"]]
    run = subprocess.run([sys.executable, str(CHECK), str(path), json.dumps(coords)], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert got["states"] == parse_storage(path).labels[1:] and got["n_controls"] == 0
    np.testing.assert_array_equal(got["time"], traj.time)
    np.testing.assert_array_equal(np.array(got["states_values"]),
                                  np.column_stack([traj["theta1"], traj["theta1_dot"], traj["smd.r"], traj["smd.r_dot"]]))
    assert not got["nan_speed"]
    np.testing.assert_array_equal(np.array(got["u"]), np.column_stack([traj["theta1_dot"], traj["smd.r_dot"]]))
    np.testing.assert_array_equal(np.array(got["q"]), np.column_stack([traj["theta1"], traj["smd.r"]]))


def test_run_folder_without_rates_has_no_states_file(tmp_path):
    from equipoise.report.rundir import write_run

    traj = _traj()
    files = write_run(traj.select(["theta1", "smd.r"]), tmp_path / "run", animation=False)
    assert "states_sto" not in files and "coordinates_mot" in files
