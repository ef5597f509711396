"""Fuzz campaign: mutated scenario files through the Python loader and the CLI.

Every case starts from a shipped example (``examples/scenarios/*.yaml``) and
applies one to three mutations, structural (delete, duplicate, wrap, nest,
swap, retype a node, an alias bomb, deep nesting, truncated or corrupted
text) or by value (huge, tiny, negative, non-finite, zero numbers; names
that collide with derived columns or that writers refuse).  A case passes
when the loader returns a scenario or raises one of equipoise's input errors
(``InvalidModelError``, a ``ValueError``), and, through the CLI, when the
command exits 0, 1 or 2 without a traceback.  Anything else is a *crash*;
a case that runs past its time limit is a *hang*.

    python scripts/fuzz.py --loader 5000 --cli 200 --seed 0 [--subprocesses]

Seeded: the same seed gives the same cases.  ``run_loader_cases`` and
``mutated_cases`` are imported by the test suite for a short version.
"""

from __future__ import annotations

import argparse
import copy
import os
import random
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples" / "scenarios").glob("*.yaml"))

NUMBERS = [0, -0.0, 1, -1, 1e300, -1e308, 1e200, 1e-320, 5e-324, 1e-12, 1e13, -1e13, 2**63, -2**63, 10**400,
           ".nan", ".inf", "-.inf", "1e-3", "1e999", 0.5, -0.5, 3.0, 1e6, 1e9]
NAMES = ["a=b", "arm/pack", "a_dot", "theta1_dot", "tau_theta1", "time", "smd.Fx", "x y", "", " ", "é",
         "a" * 300, "world", "tip2", "link1", "theta1", "smd", "null", "1", "a\tb", "a,b", "a\"b", "#x", "-"]
JUNK = [None, True, False, [], {}, [[1, 2], [3]], {"a": 1}, "text", [None], {"type": None}, [1, "x", None],
        {"": 1}, ["spring-mass-damper"], {"spring-mass-damper": None}]


def _paths(node, prefix=()):
    """Every key path in the document (mappings and lists), the root included, in document order.

    Iterative: mutations nest values thousands deep, deeper than the harness itself may recurse.
    """
    out, stack = [], [(node, prefix)]
    while stack:
        cur, path = stack.pop()
        out.append(path)
        if isinstance(cur, dict):
            stack.extend((v, path + (k,)) for k, v in reversed(list(cur.items())))
        elif isinstance(cur, list):
            stack.extend((v, path + (i,)) for i, v in reversed(list(enumerate(cur))))
    return out


def _get(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def _set(doc, path, value):
    if not path:
        return value
    _get(doc, path[:-1])[path[-1]] = value
    return doc


def _delete(doc, path):
    if path:
        parent = _get(doc, path[:-1])
        del parent[path[-1]]
    return doc


def _mutate_doc(doc, rng: random.Random):
    paths = _paths(doc)
    path = rng.choice(paths)
    cur = _get(doc, path) if path else doc
    op = rng.choice(["number", "number", "name", "junk", "delete", "wrap", "nest", "swap", "duplicate_item",
                     "retype", "list_number", "scale"])
    if op == "number":
        return _set(doc, path, rng.choice(NUMBERS))
    if op == "scale" and isinstance(cur, (int, float)) and not isinstance(cur, bool):
        return _set(doc, path, cur * rng.choice([-1, 0, 1e-9, 1e9, 1e150, 10 ** rng.randint(-320, 308)]))
    if op == "name":
        return _set(doc, path, rng.choice(NAMES))
    if op == "junk":
        return _set(doc, path, copy.deepcopy(rng.choice(JUNK)))
    if op == "delete":
        return _delete(doc, path)
    if op == "wrap":
        return _set(doc, path, [cur])
    if op == "nest":
        v = cur
        for _ in range(rng.choice([2, 10, 70])):
            v = [v] if rng.random() < 0.5 else {"k": v}
        return _set(doc, path, v)
    if op == "swap":
        other = rng.choice(paths)
        if other and path and not (other[:len(path)] == path or path[:len(other)] == other):
            a, b = copy.deepcopy(_get(doc, path)), copy.deepcopy(_get(doc, other))
            _set(doc, path, b)
            _set(doc, other, a)
        return doc
    if op == "duplicate_item" and isinstance(cur, list) and cur:
        cur.append(copy.deepcopy(rng.choice(cur)))
        return doc
    if op == "retype" and isinstance(cur, dict) and "type" in cur:
        cur["type"] = rng.choice([["pendulum"], {"a": 1}, "pendulum", "rigid-payload", "point-mass-spring",
                                  "spring-mass-damper", "nope", 3, None])
        return doc
    if op == "list_number" and isinstance(cur, list):
        cur[:] = [rng.choice(NUMBERS) for _ in range(rng.choice([0, 1, 2, 3, 7]))]
        return doc
    return _set(doc, path, rng.choice(NUMBERS))


_BOMB = "b0: &b0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"b{i}: &b{i} [{', '.join([f'*b{i - 1}'] * 9)}]\n" for i in range(1, 9))


def _mutate_text(text: str, rng: random.Random) -> str:
    op = rng.choice(["truncate", "flip", "bomb", "dupkey", "tab", "binary", "anchor", "deep"])
    if op == "deep":  # deeper than any walker may recurse
        n = rng.choice([200, 1200, 100_000])
        where = rng.choice(["model:\n", "horizon:\n", "equipment:\n"])
        return text.replace(where, where + "  deep_x: " + "[" * n + "]" * n + "\n", 1)
    if op == "truncate":
        return text[: rng.randrange(len(text))]
    if op == "flip":
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 5)):
            b[rng.randrange(len(b))] = rng.randrange(32, 127)
        return b.decode("utf-8", "replace")
    if op == "bomb":
        return _BOMB + text.replace("horizon:", "horizon_x: *b8\nhorizon:", 1) if rng.random() < 0.5 \
            else _BOMB + text.replace("model:", "model: *b8\nmodel_x:", 1)
    if op == "dupkey":
        lines = text.splitlines()
        i = rng.randrange(len(lines))
        return "\n".join(lines[: i + 1] + [lines[i]] + lines[i + 1:])
    if op == "tab":
        return text.replace("  ", "\t", 1)
    if op == "binary":
        return "\x00\x01\x02" + text
    # an anchor reused in two places: a shared node
    return text.replace("model:", "model: &m", 1).replace("horizon:", "alias_x: *m\nhorizon:", 1)


def _mild(doc, rng: random.Random):
    """One number scaled by 0.5-2 or its sign flipped: a file that still loads, but runs differently."""
    leaves = [p for p in _paths(doc) if p and isinstance(_get(doc, p), (int, float))
              and not isinstance(_get(doc, p), bool)]
    if leaves:
        p = rng.choice(leaves)
        _set(doc, p, _get(doc, p) * rng.choice([0.5, 0.9, 1.1, 2.0, -1.0]))
    return doc


def mutated_cases(n: int, seed: int, *, mild: float = 0.0):
    """``n`` seeded cases: ``(label, text)``; a fraction ``mild`` only rescale one number (most still run)."""
    rng = random.Random(seed)
    bases = [(p.name, p.read_text()) for p in EXAMPLES]
    for k in range(n):
        name, text = rng.choice(bases)
        if rng.random() < mild:
            yield f"{k}:{name}:mild", yaml.safe_dump(_mild(yaml.safe_load(text), rng), sort_keys=False)
            continue
        if rng.random() < 0.2:
            yield f"{k}:{name}:text", _mutate_text(text, rng)
            continue
        doc = yaml.safe_load(text)
        for _ in range(rng.choice([1, 1, 2, 3])):
            doc = _mutate_doc(doc, rng)
        try:
            out = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
        except (yaml.YAMLError, RecursionError, ValueError):
            out = text
        yield f"{k}:{name}:doc", out


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout()


def run_loader_cases(cases, *, per_case_s: float = 10.0, folder: Path | None = None) -> dict:
    """Load each ``(label, text)`` case; ``{"ok", "refused", "crashes": [...], "hangs": [...]}``."""
    from equipoise.errors import InputError
    from equipoise.scenario.loader import load_scenario

    folder = Path(folder or tempfile.mkdtemp(prefix="equipoise-fuzz-"))
    stats = {"ok": 0, "refused": 0, "crashes": [], "hangs": []}
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for label, text in cases:
            path = folder / "case.yaml"
            path.write_text(text, encoding="utf-8", errors="surrogateescape")
            signal.setitimer(signal.ITIMER_REAL, per_case_s)
            try:
                load_scenario(path)
                stats["ok"] += 1
            except (InputError, ValueError):
                stats["refused"] += 1
            except _Timeout:
                stats["hangs"].append(label)
            except Exception as exc:  # noqa: BLE001 - the point: anything else is a crash
                stats["crashes"].append((label, f"{type(exc).__name__}: {str(exc)[:200]}"))
                if os.environ.get("FUZZ_TRACEBACKS"):
                    import traceback
                    traceback.print_exc()
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        signal.signal(signal.SIGALRM, old)
    return stats


_METHODS = ("reference", "rk4", "euler", "cosim")


def _cli_args(path: Path, out: Path, rng: random.Random) -> list[str]:
    return ["simulate", str(path), "--t-end", rng.choice(["0.02", "0.05"]), "--dt", rng.choice(["0.001", "0.01"]),
            "--method", rng.choice(_METHODS), "--no-animation", "--out", str(out)]


def run_cli_cases(cases, *, per_case_s: float = 60.0, folder: Path | None = None, subprocesses: bool = False,
                  seed: int = 0) -> dict:
    """``equipoise simulate`` on each case (short horizon); exit 0/1/2 without a traceback passes.

    In-process (typer's ``CliRunner``, one import for all cases; an exception that escapes the
    command is a traceback) unless ``subprocesses``.  Kernels run in the VM (``EQUIPOISE_COMPILE=0``)
    except for one case in ten: every mutated model would otherwise be compiled anew.
    """
    folder = Path(folder or tempfile.mkdtemp(prefix="equipoise-fuzz-cli-"))
    rng = random.Random(seed)
    stats = {"exit0": 0, "exit1": 0, "exit2": 0, "crashes": [], "hangs": []}
    if not subprocesses:
        from typer.testing import CliRunner

        from equipoise.cli import app

        runner = CliRunner()
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for k, (label, text) in enumerate(cases):
            path = folder / "case.yaml"
            path.write_text(text, encoding="utf-8", errors="surrogateescape")
            args = _cli_args(path, folder / "out", rng)
            compile_ = "1" if k % 10 == 0 else "0"
            if subprocesses:
                env = {**os.environ, "EQUIPOISE_COMPILE": compile_,
                       "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
                try:
                    r = subprocess.run([sys.executable, "-m", "equipoise", *args], capture_output=True, text=True,
                                       timeout=per_case_s, env=env, preexec_fn=_limit_memory)
                except subprocess.TimeoutExpired:
                    stats["hangs"].append(label)
                    continue
                code, tb = r.returncode, "Traceback" in r.stderr
                last = r.stderr.strip().splitlines()[-1:]
            else:
                os.environ["EQUIPOISE_COMPILE"] = compile_
                from equipoise.codegen.cache import find_compiler

                find_compiler.cache_clear()  # it reads EQUIPOISE_COMPILE once
                signal.setitimer(signal.ITIMER_REAL, per_case_s)
                try:
                    r = runner.invoke(app, args)
                except _Timeout:
                    stats["hangs"].append(label)
                    continue
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                if isinstance(r.exception, _Timeout):
                    stats["hangs"].append(label)
                    continue
                code = r.exit_code
                tb = r.exception is not None and not isinstance(r.exception, SystemExit)
                last = [f"{type(r.exception).__name__}: {r.exception}"] if tb else []
            if tb or code not in (0, 1, 2):
                stats["crashes"].append((label, f"exit {code}: {last} ({' '.join(args[2:-2])})"))
            else:
                stats[f"exit{code}"] += 1
    finally:
        signal.signal(signal.SIGALRM, old)
        os.environ.pop("EQUIPOISE_COMPILE", None)
    return stats


def _limit_memory(gib: float = 4.0) -> None:
    limit = int(gib * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--loader", type=int, default=5000, help="cases through the Python loader")
    ap.add_argument("--cli", type=int, default=200, help="cases through `equipoise simulate`")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=3600.0, help="stop starting new cases after this many s")
    ap.add_argument("--subprocesses", action="store_true", help="run each CLI case as its own process (slow)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    sys.setrecursionlimit(1000)  # the interpreter's default: a deep document must not need more
    _limit_memory()
    t0 = time.monotonic()

    def bounded(gen):
        for c in gen:
            if time.monotonic() - t0 > args.time_limit:
                return
            yield c

    lo = run_loader_cases(bounded(mutated_cases(args.loader, args.seed)))
    print(f"loader: {lo['ok'] + lo['refused'] + len(lo['crashes']) + len(lo['hangs'])} cases, {lo['ok']} loaded, "
          f"{lo['refused']} refused, {len(lo['crashes'])} tracebacks, {len(lo['hangs'])} hangs "
          f"({time.monotonic() - t0:.0f} s)")
    for label, msg in lo["crashes"][:20]:
        print(f"  crash {label}: {msg}")
    t1 = time.monotonic()
    cl = run_cli_cases(bounded(mutated_cases(args.cli, args.seed + 1, mild=0.4)), subprocesses=args.subprocesses,
                       seed=args.seed)
    print(f"cli: {cl['exit0'] + cl['exit1'] + cl['exit2'] + len(cl['crashes']) + len(cl['hangs'])} cases, "
          f"exit 0: {cl['exit0']}, exit 1: {cl['exit1']}, exit 2: {cl['exit2']}, {len(cl['crashes'])} tracebacks, "
          f"{len(cl['hangs'])} hangs ({time.monotonic() - t1:.0f} s)")
    for label, msg in cl["crashes"][:20]:
        print(f"  crash {label}: {msg}")
    bad = lo["crashes"] + lo["hangs"] + cl["crashes"] + cl["hangs"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
