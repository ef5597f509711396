"""Benchmark: a whole ``equipoise simulate`` process against a fresh Python running MuJoCo.

What a user waits for at the command line: ``python -m equipoise simulate
two-link-smd --out DIR`` (the default reference run, every file: data, figures,
report; with and without ``--no-animation``), against its peer, a fresh
``python -c`` that imports MuJoCo, compiles the same model from its MJCF
(:func:`equipoise.export.mujoco.to_mjcf`, written beforehand), rolls it out for
3 s with ``mujoco.rollout`` (RK4, 1 ms) and saves the states.

Timing: each round starts each process once, the three alternating; wall time
and CPU time (user + system of the process and the children it waited for, from
``os.wait4``) are recorded, and the table shows medians and minima over the
rounds, with the load average before and after.  Both sides run with bytecode
caching on, in a private cache (``PYTHONPYCACHEPREFIX``) filled by a first,
untimed round, as an installed package runs; the kernel cache is warm (the
first round builds it).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from equipoise.bench.common import BenchTable
from equipoise.cases import get_case

ROUNDS = 7
GOALS = {"no-animation": 1.0, "everything": 2.0}  # seconds of wall time
COLUMNS = ["process", "wall [s] median", "wall min", "CPU [s] median", "CPU min", "ratio to peer (wall medians)",
           "goal [s]", "met"]

PEER = """
import sys
import numpy as np
import mujoco
from mujoco import rollout
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
d.qpos[:] = [float(v) for v in sys.argv[3].split(",")]
spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
s0 = np.empty(mujoco.mj_stateSize(m, spec))
mujoco.mj_getState(m, d, s0, spec)
states, _ = rollout.rollout(m, d, s0[None], nstep=int(round(3.0 / m.opt.timestep)))
np.save(sys.argv[2], states)
"""


def _timed(cmd, env) -> tuple[float, float]:
    """``(wall, CPU)`` seconds of one process run to its end (its output discarded; a failure raises)."""
    with tempfile.TemporaryFile() as err:  # a file, not a pipe: a chatty child never blocks on it
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = code = os.waitstatus_to_exitcode(status)
        if code:
            err.seek(0)
            text = err.read().decode(errors="replace").strip()[-500:]
            raise RuntimeError(f"{' '.join(map(str, cmd[:4]))}... failed ({code}): {text}")
    return wall, usage.ru_utime + usage.ru_stime


def run(*, quick: bool = False) -> BenchTable:
    from equipoise.export.mujoco import load, state_map, to_mjcf

    rounds = 1 if quick else ROUNDS
    case = get_case("two-link-smd")
    with tempfile.TemporaryDirectory(prefix="equipoise-bench-cli-") as tmp:
        tmp = Path(tmp)
        xml = tmp / "two_link_smd.xml"
        xml.write_text(to_mjcf(case.system.model, timestep=1e-3, integrator="RK4"))
        model = case.system.model
        qpos, _ = state_map(model, load(model, timestep=1e-3)).to_mujoco(case.x0)  # the case's start, at rest
        q0 = ",".join(repr(float(v)) for v in qpos)
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
        src = str(Path(__file__).resolve().parents[2])  # this checkout's equipoise, first on the path
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "") if env.get("PYTHONPATH") else src
        runs = {
            "equipoise simulate two-link-smd --no-animation":
                [sys.executable, "-m", "equipoise", "simulate", "two-link-smd", "--out", str(tmp / "a"),
                 "--no-animation"],
            "equipoise simulate two-link-smd (everything)":
                [sys.executable, "-m", "equipoise", "simulate", "two-link-smd", "--out", str(tmp / "b")],
            "peer: python + MuJoCo, compile MJCF, rollout 3 s":
                [sys.executable, "-c", PEER, str(xml), str(tmp / "states.npy"), q0],
        }
        load0 = os.getloadavg()
        for cmd in runs.values():  # untimed: fills the bytecode and kernel caches
            _timed(cmd, env)
        times = {k: [] for k in runs}
        for _ in range(rounds):
            for k, cmd in runs.items():
                times[k].append(_timed(cmd, env))
        load1 = os.getloadavg()
    table = BenchTable("whole process: equipoise simulate two-link-smd (reference, 3 s, every file) vs "
                       "a fresh Python running MuJoCo", COLUMNS)
    peer = statistics.median(w for w, _ in times["peer: python + MuJoCo, compile MJCF, rollout 3 s"])
    for k, ts in times.items():
        walls, cpus = [w for w, _ in ts], [c for _, c in ts]
        wall = statistics.median(walls)
        goal = GOALS["no-animation"] if "no-animation" in k else GOALS["everything"] if "everything" in k else None
        table.add(k, wall, min(walls), statistics.median(cpus), min(cpus), wall / peer,
                  "—" if goal is None else goal, "—" if goal is None else ("yes" if wall < goal else "no"))
    table.notes.append(f"{rounds} interleaved rounds after one untimed round; CPU = user + system of the process and "
                       f"the children it waited for (the figures and the animation render in child processes, so "
                       f"CPU can exceed wall); load average {load0[0]:.2f} before, {load1[0]:.2f} after, on "
                       f"{os.cpu_count()} CPUs")
    return table
