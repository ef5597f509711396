"""Shared by tests/opensim/: OpenSim in a subprocess (it cannot share a process with CasADi), and test models."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from shared_models import every_equipment, spatial_arm  # noqa: F401 (the OpenSim tests' models)

CHECK = Path(__file__).with_name("osim_check.py")


def have_opensim() -> bool:
    return importlib.util.find_spec("opensim") is not None


def opensim(request: dict, tmp_path: Path) -> dict:
    """What ``osim_check.py`` answers to ``request`` (see its docstring); skips when opensim is absent."""
    # opensim is an optional extra (a ~220 MB wheel): skipped, not failed, without it
    if not have_opensim():
        pytest.skip("opensim is not installed (pip install opensim): the OpenSim cross-check did not run")
    req = tmp_path / "request.json"
    req.write_text(json.dumps(request))
    run = subprocess.run([sys.executable, str(CHECK), str(req)], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


