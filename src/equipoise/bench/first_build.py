"""The first ``simulate`` with an empty kernel cache, against MuJoCo's model compile and first rollout.

What a user waits for before the first result on a new model: equipoise
builds the SX expressions, generates C and runs gcc (the run and its output
columns, one library, in two units compiled at once for long steps; a long
one in the background while the run starts in CasADi's VM), then runs;
MuJoCo parses and compiles its model, then rolls out.  Planar chains of
N = 8, 32, 128 uniform links, RK4, 1 s at dt = 1e-3.

Each equipoise measurement is a fresh Python process with a fresh private
cache folder (``EQUIPOISE_CACHE_DIR``), so nothing is reused: the time is that
of the first call inside it (imports excluded), CPU of the process and of its
compilers, and wall.  MuJoCo's is measured in this process (the XML is
generated beforehand).  Goals: < 2 s at N = 32, < 10 s at N = 128.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

from equipoise.bench.common import BenchTable

SIZES = (8, 32, 128)
T_END, DT = 1.0, 1e-3
GOALS_S = {32: 2.0, 128: 10.0}
COLUMNS = ["chain", "first result CPU [s]", "first result wall [s]", "VM steps", "built CPU [s]", "of it gcc [s]",
           "built wall [s]", "library [kB]", "MuJoCo compile + rollout CPU [s]", "MuJoCo wall [s]", "goal", "met"]

_CHILD = r"""
import json, os, resource, sys, time
import numpy as np
from equipoise.model.builders import planar_chain
from equipoise.simulation.run import simulate
from equipoise.system.assembly import assemble
n, t_end, dt = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
def children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime
c0, p0, w0 = children(), time.process_time(), time.perf_counter()
system = assemble(planar_chain([1.0] * n, [1.0] * n, name=f"chain{n}"))
x0 = np.zeros(system.nx)
x0[:n] = 0.3
traj = simulate(system, x0, t_end=t_end, dt=dt, method="rk4")
c1, p1, w1 = children(), time.process_time(), time.perf_counter()
import threading
for th in threading.enumerate():  # a library still being built in the background
    if th is not threading.main_thread():
        th.join()
c2, p2, w2 = children(), time.process_time(), time.perf_counter()
d = os.environ["EQUIPOISE_CACHE_DIR"]
size = sum(os.path.getsize(os.path.join(d, f)) for f in os.listdir(d) if f.endswith(".so"))
print(json.dumps({"cpu": p1 - p0 + c1 - c0, "wall": w1 - w0, "vm_steps": traj.meta["solver"].get("vm_steps", 0),
                  "built_cpu": p2 - p0 + c2 - c0, "gcc": c2 - c0, "built_wall": w2 - w0, "so_bytes": size}))
"""


def first_simulate(n: int, *, t_end: float = T_END, dt: float = DT) -> dict:
    """Seconds to the first simulate's result of an ``n``-link chain in a fresh process with an empty cache
    (``cpu``, ``wall``, and ``vm_steps`` run in the VM) and until its library is built (``built_cpu``, ``gcc``,
    ``built_wall``); ``so_bytes``: the library."""
    with tempfile.TemporaryDirectory(prefix="equipoise-first-build-") as tmp:
        cache = os.path.join(tmp, "kernels")
        env = {**os.environ, "EQUIPOISE_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", _CHILD, str(n), repr(t_end), repr(dt)], env=env,
                             capture_output=True, text=True, check=True).stdout
        return json.loads(out.strip().splitlines()[-1])


def mujoco_first_rollout(n: int, *, t_end: float = T_END, dt: float = DT) -> tuple[float, float]:
    """``(CPU, wall)`` seconds of MuJoCo's model compile from XML plus its first rollout (``n`` links)."""
    import mujoco
    import numpy as np
    from mujoco import rollout

    from equipoise.export.mujoco import to_mjcf
    from equipoise.model.builders import planar_chain

    xml = to_mjcf(planar_chain([1.0] * n, [1.0] * n, name=f"chain{n}"), timestep=dt, integrator="RK4")
    steps = int(round(t_end / dt))
    c, t = time.process_time(), time.perf_counter()
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    rollout.rollout(m, d, state0[None], nstep=steps)
    return time.process_time() - c, time.perf_counter() - t


def run(*, quick: bool = False) -> BenchTable:
    sizes = (2, 8) if quick else SIZES
    t_end = 0.1 if quick else T_END
    table = BenchTable(f"first simulate with an empty kernel cache: N-link chains, RK4, {t_end:g} s at {DT:g}",
                       COLUMNS)
    for n in sizes:
        eq = first_simulate(n, t_end=t_end)
        mj_cpu, mj_wall = mujoco_first_rollout(n, t_end=t_end)
        goal = GOALS_S.get(n)
        table.add(f"N={n}", eq["cpu"], eq["wall"], eq["vm_steps"], eq["built_cpu"], eq["gcc"], eq["built_wall"],
                  eq["so_bytes"] / 1e3, mj_cpu, mj_wall,
                  f"< {goal:g} s" if goal else "—", ("yes" if eq["cpu"] < goal else "no") if goal else "—")
    table.notes.append("equipoise: a fresh process and cache per chain, imports excluded; first result: until "
                       "simulate returns (a long step's library builds in the background meanwhile while the run "
                       "starts in the VM: VM steps); built: until that build has finished too; CPU = the "
                       "process's own plus its compilers'; the goal is judged on the first result's CPU")
    table.notes.append("library [kB]: the compiled library (.so) the cache holds afterwards")
    table.notes.append(f"MuJoCo: MjModel.from_xml_string + the first rollout, in this process; load average "
                       f"{os.getloadavg()[0]:.1f} at the end")
    return table
