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
