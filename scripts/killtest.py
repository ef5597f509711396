"""Kill campaign: SIGKILL writers at random moments and race writers on one ``--out``.

For each command (``simulate``, ``study primary``, ``predict``) one complete
run is written first; then the command is started again over the same folder
with other options and killed after a seeded random fraction of a full run's
time.  After every kill, the folder must either be accepted by every reader
as one run (its ``manifest.json`` matches every file; for ``simulate``,
``load_run`` and ``read_summary`` agree on the horizon) or be refused.  Then
``--writers`` processes write the same ``--out`` at once: every one must exit
0 or 2 ("another run is writing"), at least one 0, and the folder must be one
run.

    python scripts/killtest.py --kills 20 --writers 3 --seed 0
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

COMMANDS = {
    "simulate": (["simulate", "one-link-smd", "--no-animation", "--t-end"], ["0.2", "0.3"]),
    "study": (["study", "primary", "one-link-smd", "--solver", "rk4", "--dt", "0.01", "--t-end"], ["0.05", "0.1"]),
    "predict": (["predict", "one-link-smd", "--nodes", "20", "--task", "lift", "--starts"], ["1", "2"]),
}


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _args(cmd: str, k: int, out: Path) -> list[str]:
    base, values = COMMANDS[cmd]
    return [sys.executable, "-m", "equipoise", *base, values[k % 2], "--out", str(out)]


def judge(cmd: str, out: Path) -> str:
    """``accepted`` (one complete run), ``refused``, or ``MIXED`` (a reader accepted a folder of two runs)."""
    from equipoise.report.rundir import load_run, read_summary
    from equipoise.results.runfolder import RunFolderError, verify_run_folder

    try:
        files = verify_run_folder(out)["files"]
    except RunFolderError:
        return "refused"
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name != "manifest.json")
    if on_disk != sorted(files):
        return "MIXED"
    if cmd == "simulate":
        traj, summary = load_run(out), read_summary(out)
        if abs(traj.time[-1] - summary["options"]["t_end"]) > 1e-12 or traj.meta["options"] != summary["options"]:
            return "MIXED"
    summary = json.loads((out / "summary.json").read_text())
    return "accepted" if summary else "MIXED"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=20, help="kills in all, spread over the commands")
    ap.add_argument("--writers", type=int, default=3, help="concurrent writers per command")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--commands", default="simulate,study,predict")
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    cmds = args.commands.split(",")
    root = Path(tempfile.mkdtemp(prefix="equipoise-kill-"))
    bad = 0
    for ci, cmd in enumerate(cmds):
        out = root / cmd
        t0 = time.monotonic()
        r = subprocess.run(_args(cmd, 0, out), env=_env(), capture_output=True, text=True, timeout=900)
        full = time.monotonic() - t0
        if r.returncode != 0:
            print(f"{cmd}: the first run failed:\n{r.stderr[-2000:]}")
            return 2
        counts: dict[str, int] = {}
        n = args.kills // len(cmds) + (1 if ci < args.kills % len(cmds) else 0)
        for k in range(n):
            p = subprocess.Popen(_args(cmd, k + 1, out), env=_env(), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
            time.sleep(rng.uniform(0.2, 1.1) * full)
            p.send_signal(signal.SIGKILL)
            p.wait()
            verdict = judge(cmd, out)
            if any(x.name.startswith(".") for x in out.rglob("*")) if out.is_dir() else False:
                verdict = "MIXED"  # a hidden temporary file inside the folder
            counts[verdict] = counts.get(verdict, 0) + 1
        procs = [subprocess.Popen(_args(cmd, w, out), env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True) for w in range(args.writers)]
        codes = []
        for p in procs:
            _, err = p.communicate(timeout=900)
            busy = "another run is writing" in err.replace("\n", " ")
            codes.append(p.returncode if p.returncode == 0 or (p.returncode == 2 and busy) else f"bad {p.returncode}")
        race = judge(cmd, out)
        ok = counts.get("MIXED", 0) == 0 and race == "accepted" and 0 in codes and \
            all(c in (0, 2) for c in codes)
        bad += not ok
        print(f"{cmd}: {n} kills (full run {full:.1f} s): " + ", ".join(f"{v} {c}" for v, c in sorted(counts.items()))
              + f"; {args.writers} concurrent writers exited {codes}, folder {race}")
    print(f"load average {os.getloadavg()[0]:.1f}; {'PASS' if not bad else 'FAIL'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
