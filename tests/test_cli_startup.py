"""The command line starts without the heavy libraries: a structural check (what is imported), not a timing.

``equipoise cases`` lists the built-in cases: it needs neither the kernel
(CasADi, NumPy) nor plotting (matplotlib), files (h5py), SciPy or pydantic.
"""

import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
# pydantic: typer 0.26+ imports it for every option it coerces (about 0.13 s per command)
HEAVY = ("matplotlib", "h5py", "scipy", "casadi", "numpy", "PIL", "pydantic")


def test_cases_imports_no_heavy_library():
    probe = ("import runpy, sys\n"
             "sys.argv = ['equipoise', 'cases']\n"
             "try:\n    runpy.run_module('equipoise', run_name='__main__')\n"
             "except SystemExit as exc:\n    assert not exc.code, exc.code\n"
             f"print(' '.join(sorted(m for m in {HEAVY!r} if m in sys.modules)), file=sys.stderr)\n")
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "two-link-smd" in res.stdout
    assert res.stderr.strip().splitlines()[-1:] in ([], [""]), f"imported: {res.stderr.strip().splitlines()[-1]}"


def test_simulate_renders_its_figures_in_children_and_imports_no_matplotlib(tmp_path):
    """``simulate`` writes every figure (in the figures' worker) while the command's own process never imports
    matplotlib or SciPy: their imports and the rendering overlap the run and the data files."""
    out = tmp_path / "run"
    probe = ("import runpy, sys\n"
             f"sys.argv = ['equipoise', 'simulate', 'two-link-smd', '--t-end', '0.2', '--no-animation', "
             f"'--out', {str(out)!r}]\n"
             "try:\n    runpy.run_module('equipoise', run_name='__main__')\n"
             "except SystemExit as exc:\n    assert not exc.code, exc.code\n"
             "print(' '.join(sorted(m for m in ('matplotlib', 'scipy') if m in sys.modules)), file=sys.stderr)\n")
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stderr.strip().splitlines()[-1:] in ([], [""]), f"imported: {res.stderr.strip().splitlines()[-1]}"
    import json

    listed = json.loads((out / "manifest.json").read_text())["files"]
    for name in ("coordinates.png", "equipment_loads.png", "trajectory.csv", "report.html"):
        assert name in listed and (out / name).stat().st_size > 0
