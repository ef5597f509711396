"""Performance benchmarks (``equipoise bench``; scripts in ``benchmarks/``).

Each benchmark returns a :class:`~equipoise.bench.common.BenchTable` of
medians over repeats, with its peer measured in the same process run.
They are never timed unit tests.  The peers (Pinocchio, MuJoCo) are the
``bench`` extra (``pip install -e '.[bench]'``); a benchmark whose peer is
missing raises :class:`~equipoise.errors.PeerUnavailableError` before it
starts.
"""

from __future__ import annotations

import importlib

from equipoise.errors import PeerUnavailableError

BENCHMARKS = {
    "dynamics": "equipoise.bench.dynamics",
    "fastcall": "equipoise.bench.fastcall",
    "rollout": "equipoise.bench.rollout",
    "first-build": "equipoise.bench.first_build",
    "cosim": "equipoise.bench.cosim",
    "batch": "equipoise.bench.batch",
    "prediction": "equipoise.bench.prediction",
    "humans": "equipoise.bench.humans",
    "prediction-scaling": "equipoise.bench.prediction_scaling",
    "sweep": "equipoise.bench.sweep",
    "cli": "equipoise.bench.cli_process",
}

# the peer library each benchmark measures against: (module imported, what pip installs)
PEERS = {
    "dynamics": [("pinocchio", "pin")],
    "rollout": [("mujoco", "mujoco")],
    "first-build": [("mujoco", "mujoco")],
    "cli": [("mujoco", "mujoco")],
}

INSTALL_HINT = "pip install -e '.[bench]'"


def check_peers(names) -> None:
    """Raise :class:`PeerUnavailableError` naming the ``bench`` extra if a peer of any of ``names`` is missing."""
    missing: dict[str, list[str]] = {}
    for name in names:
        for module, package in PEERS.get(name, []):
            try:
                importlib.import_module(module)
            except ImportError:
                missing.setdefault(package, []).append(name)
    if missing:
        # short enough for one line of an 80-column terminal
        what = ", ".join(f"'{p}' (bench {', '.join(ns)})" for p, ns in missing.items())
        raise PeerUnavailableError(f"{what} not installed: {INSTALL_HINT}")


def run_benchmark(name: str, *, quick: bool = False):
    """Run one benchmark (``quick``: a smoke run of small sizes and one repeat, no C++ peer build)."""
    if name not in BENCHMARKS:
        raise KeyError(f"unknown benchmark '{name}'; available: {', '.join(BENCHMARKS)}")
    check_peers([name])
    return importlib.import_module(BENCHMARKS[name]).run(quick=quick)
