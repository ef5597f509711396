"""Benchmark 1: forward and inverse dynamics per call, equipoise vs Pinocchio ``aba``/``rnea``.

Models: the thesis model (two links + SMD, with its joint spring-damper)
and planar chains of N = 2, 8, 32, 128 uniform links.  Both sides run in
compiled loops over the same many random inputs, so the ratio is about the
algorithms, not Python:

* equipoise: CasADi-generated C of the kernel's ``forward_dynamics`` (its
  recursive O(N) ABA) and ``inverse_dynamics`` (RNEA), gcc at its default flags (``-O1``), called in
  a generated C loop (:mod:`equipoise.codegen.fastmap`);
* Pinocchio: ``aba``/``rnea`` in a C++ loop compiled against the ``pin``
  wheel's headers at ``-O3`` (:mod:`equipoise.bench.pinocchio_loop`), with
  the joint springs added around the call so both compute the same thing.

For context: each Function called once per input from Python (CasADi's VM
``f(q, v, tau)``), and Pinocchio's Python ``aba``/``rnea``.  Reported:
medians over repeats in µs per call, the ratio, the agreement of the two
results, the generated code size and build time, and the scaling exponent
in N (log-log fit over N = 8..128).  Target: ≥ 5× faster than Pinocchio,
cost linear in N.

Times are medians of this process's CPU time (``time.process_time``) over
rounds in which the two sides alternate, so that other work on a shared
machine neither counts nor skews the ratio.
"""

from __future__ import annotations

import logging
import time

import casadi as ca
import numpy as np

from equipoise.cases import get_case
from equipoise.codegen.cache import find_compiler, generate_source
from equipoise.codegen.compiler import DEFAULT_FLAGS
from equipoise.dynamics import kernel as K
from equipoise.codegen.fastmap import make_map
from equipoise.model.builders import planar_chain
from equipoise.model.description import Model
from equipoise.bench import pinocchio_loop
from equipoise.bench.common import BenchTable, median_times

log = logging.getLogger("equipoise.bench")

TARGET_RATIO = 5.0
CHAIN_SIZES = (2, 8, 32, 128)
FIT_FROM = 8
REPEATS = 11
LINEAR_EXPONENT_MAX = 1.1  # "linear in N": slope of the instruction count between the two largest chains
JUDGE_FROM = 32
COLUMNS = ["model", "nv", "call", "equipoise C loop [µs]", "Pinocchio C++ loop [µs]", "ratio",
           "CasADi from Python [µs]", "Pinocchio from Python [µs]", "max rel. diff", "instructions", "C [kB]",
           "build [s]", "target", "met"]


def benchmark_models(*, quick: bool = False) -> list[tuple[str, Model]]:
    sizes = CHAIN_SIZES[:2] if quick else CHAIN_SIZES
    out = [("two-link + SMD", get_case("two-link-smd").system.model)]
    out += [(f"chain N={n}", planar_chain([1.0] * n, [1.0] * n, name=f"chain{n}")) for n in sizes]
    return out


def dynamics_functions(model: Model) -> dict[str, ca.Function]:
    """``fd(q, v, tau) -> a`` and ``id(q, v, a) -> tau``, the kernel's (as in ``model_functions``).

    Built alone: ``model_functions`` also builds the dense mass matrix and
    every site's kinematics and Jacobian, which is O(N²) and takes tens of
    seconds for N = 128.
    """
    n = model.nv
    q, v, u = (ca.SX.sym(s, n) for s in ("q", "v", "u"))
    return {"fd": ca.Function("fd", [q, v, u], [K.forward_dynamics(model, q, v, u)], ["q", "v", "tau"], ["a"]),
            "id": ca.Function("id", [q, v, u], [K.inverse_dynamics(model, q, v, u)], ["q", "v", "a"], ["tau"])}


def _springs(model: Model, v_index: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint spring ``k, c, q0`` per coordinate, permuted to Pinocchio ``v`` order."""
    k, c, q0 = (np.zeros(model.nv) for _ in range(3))
    for i, j in enumerate(model.coordinate_joints):
        if j.spring is not None:
            p = v_index[i]
            k[p], c[p], q0[p] = j.spring.k, j.spring.c, j.spring.q0
    return k, c, q0


def _python_loop(f, cols, count: int):
    def loop():
        for j in range(count):
            f(*[c[:, j] for c in cols])
    return loop


def _rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def _fit_exponent(sizes, times) -> float:
    return float(np.polyfit(np.log(sizes), np.log(times), 1)[0])


def run(*, quick: bool = False, build_peer: bool | None = None) -> BenchTable:
    """Benchmark 1 (``quick``: thesis model and N = 2, 8, few inputs, one repeat).

    ``build_peer=False`` uses the Pinocchio C++ loop only if it is already
    built (cached); otherwise that peer is reported as skipped, and Pinocchio
    from Python is the only peer.  The default builds it except in a quick
    run (its build takes minutes, more than the whole quick run).
    """
    if build_peer is None:
        build_peer = not quick
    table = BenchTable("1. dynamics per call: equipoise generated C vs Pinocchio aba/rnea (C++ loop)", COLUMNS)
    if find_compiler() is None:
        table.notes.append("no C compiler (or EQUIPOISE_COMPILE=0): nothing to benchmark")
        return table
    loop, peer_note = _peer(build_peer)
    table.notes.append(peer_note)
    rng = np.random.default_rng(0)
    scaling: dict[str, list[tuple[int, float]]] = {}
    for label, model in benchmark_models(quick=quick):
        for row in _measure_model(model, loop, rng, quick=quick):
            call, t_ours, t_pin = row["call"], row["ours"], row["pin"]
            ratio = None if t_pin is None else t_pin / t_ours
            met = "n/a" if ratio is None else ("yes" if ratio >= TARGET_RATIO else "no")
            table.add(label, model.nv, call, t_ours, _opt(t_pin), _opt(ratio), row["vm"], row["pin_py"],
                      row["diff"], row["instr"], row["c_kb"], row["build_s"], f"≥ {TARGET_RATIO:g}×", met)
            if label.startswith("chain"):
                ours_name, pin_name = call.split(" / ")
                scaling.setdefault(f"equipoise {ours_name}", []).append((model.nv, t_ours))
                scaling.setdefault(f"equipoise {ours_name} instructions", []).append((model.nv, float(row["instr"])))
                if t_pin is not None:
                    scaling.setdefault(f"Pinocchio {pin_name}", []).append((model.nv, t_pin))
    i_ratio, i_model, i_call = (COLUMNS.index(c) for c in ("ratio", "model", "call"))
    ratios = [(r[i_ratio], r[i_model], r[i_call]) for r in table.rows if isinstance(r[i_ratio], float)]
    if ratios:
        low = min(ratios)
        table.notes.append(f"target ≥ {TARGET_RATIO:g}× Pinocchio: met on {sum(x >= TARGET_RATIO for x, _, _ in ratios)} "
                           f"of {len(ratios)} rows; lowest {low[0]:.2f}× ({low[2]}, {low[1]})")
    table.notes.append("max rel. diff: max |equipoise - Pinocchio| / max(1, max |Pinocchio|) over the inputs, "
                       "against the C++ loop and Python Pinocchio; Pinocchio from Python adds the springs in NumPy")
    table.notes.extend(_scaling_notes(scaling))
    r = 1 if quick else REPEATS
    table.notes.append(f"times: µs per call, medians of CPU time over {r} interleaved rounds ({max(1, r // 2)} for "
                       "the calls from Python)")
    return table


def _measure_model(model: Model, loop, rng, *, quick: bool) -> list[dict]:
    """Both calls (fd/aba, id/rnea) on ``model``: times in µs per call, agreement, code size, build time."""
    import pinocchio as pin

    from equipoise.export.pinocchio import to_pinocchio

    repeats = 1 if quick else REPEATS
    nv = model.nv
    n = 200 if quick else max(500, 40_000 // nv)
    n_py = 20 if quick else 300
    ex = to_pinocchio(model)
    perm = ex.v_index  # equipoise coordinate i is Pinocchio velocity index perm[i]
    k, c, q0 = _springs(model, perm)
    loaded = loop.model(ex.model, k=k, c=c, q0=q0) if loop is not None else None
    data = ex.model.createData()
    X = [np.asfortranarray(rng.normal(size=(nv, n))) for _ in range(3)]
    P = [np.asfortranarray(np.zeros_like(x)) for x in X]
    for x, p in zip(X, P):
        p[perm] = x
    python_pin = {
        "aba": lambda q, v, u: pin.aba(ex.model, data, q, v, u - k * (q - q0) - c * v),
        "rnea": lambda q, v, a: pin.rnea(ex.model, data, q, v, a) + k * (q - q0) + c * v,
    }
    rows = []
    for name, f in dynamics_functions(model).items():
        pin_name = "aba" if name == "fd" else "rnea"
        t0 = time.perf_counter()
        m = make_map(f)
        build_s = time.perf_counter() - t0
        (ours,) = m(*X)
        m_py = min(n, 50)
        ref_py = np.column_stack([python_pin[pin_name](*[p[:, j] for p in P]) for j in range(m_py)])
        diff = _rel_diff(ours[:, :m_py], ref_py[perm])
        timed = [lambda: m(*X)]
        if loaded is not None:
            cpp = getattr(loaded, pin_name)
            diff = max(diff, _rel_diff(ours, cpp(*P)[perm]))
            timed.append(lambda: cpp(*P))
        loops = [t / n * 1e6 for t in median_times(*timed, repeats=repeats, clock=time.process_time)]
        py = [t / n_py * 1e6 for t in median_times(_python_loop(f, X, n_py), _python_loop(python_pin[pin_name], P, n_py),
                                                   repeats=max(1, repeats // 2), clock=time.process_time)]
        rows.append({
            "call": f"{name} / {pin_name}", "ours": loops[0], "pin": loops[1] if len(loops) > 1 else None,
            "vm": py[0], "pin_py": py[1], "diff": diff, "instr": f.n_instructions(),
            "c_kb": len(generate_source(f)) / 1e3, "build_s": build_s,
        })
    return rows


def _peer(build_peer: bool):
    try:
        was_cached = pinocchio_loop.cached()
        if not build_peer and not was_cached:
            return None, ("Pinocchio C++ loop: skipped (not built yet, and a quick run does not build it; a full run "
                          "builds it once, 1.5-3 min on two cores); Pinocchio from Python is the peer")
        if not was_cached:
            log.warning("equipoise bench: compiling the Pinocchio C++ loop once (1.5-3 min; cached afterwards)")
        t0 = time.perf_counter()
        loop = pinocchio_loop.build()
        how = "cached build" if was_cached else f"built now in {time.perf_counter() - t0:.0f} s (cached for later runs)"
        return loop, (f"Pinocchio C++ loop: {how}, g++ -O3; equipoise: gcc " + DEFAULT_FLAGS[0] + " (-Og past 250 kB of C); "
                      "build [s] = codegen + gcc, or a cache hit")
    except pinocchio_loop.PinocchioBuildUnavailable as exc:
        return None, f"Pinocchio C++ loop: unavailable ({exc})"


def _opt(x):
    return "—" if x is None else x


def _scaling_notes(scaling: dict[str, list[tuple[int, float]]]) -> list[str]:
    """Log-log slope against N of each time and instruction count (chains with N >= 8 when there are two).

    "Linear in N" is judged on the generated instruction count, the
    algorithm's cost, between the two largest chains (the asymptotic slope;
    small chains are cheaper per link, their base's motion has structural
    zeros), and only when the largest has N >= 32.  The times also carry the
    machine's caches (straight-line code of N = 128 exceeds the L1
    instruction cache) and its noise.
    """
    out = []
    for name, pts in scaling.items():
        big = [(n, t) for n, t in pts if n >= FIT_FROM]
        pts = big if len(big) >= 2 else pts
        if len(pts) < 2:
            continue
        e = _fit_exponent([n for n, _ in pts], [t for _, t in pts])
        line = f"scaling exponent of {name if name.endswith('instructions') else name + ' time'} in N " \
               f"(log-log fit, N = {pts[0][0]}..{pts[-1][0]}): {e:.2f}"
        if name.endswith("instructions"):
            (n1, c1), (n2, c2) = pts[-2:]
            tail = float(np.log(c2 / c1) / np.log(n2 / n1))
            verdict = (f"linear: {'yes' if tail <= LINEAR_EXPONENT_MAX else 'no'}" if n2 >= JUDGE_FROM
                       else f"linearity judged only with N >= {JUDGE_FROM}")
            line += f"; N = {n1}..{n2}: {tail:.2f} ({verdict})"
        out.append(line)
    return out
