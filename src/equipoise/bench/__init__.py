"""Performance benchmarks (``equipoise bench``; scripts in ``benchmarks/``).

Each benchmark returns a :class:`~equipoise.bench.common.BenchTable` of
medians over repeats, with its peer measured in the same process run.
They are never timed unit tests.
"""

from __future__ import annotations

import importlib

BENCHMARKS = {
    "dynamics": "equipoise.bench.dynamics",
    "rollout": "equipoise.bench.rollout",
    "cosim": "equipoise.bench.cosim",
    "batch": "equipoise.bench.batch",
    "prediction": "equipoise.bench.prediction",
    "prediction-scaling": "equipoise.bench.prediction_scaling",
}


def run_benchmark(name: str, *, quick: bool = False):
    if name not in BENCHMARKS:
        raise KeyError(f"unknown benchmark '{name}'; available: {', '.join(BENCHMARKS)}")
    return importlib.import_module(BENCHMARKS[name]).run(quick=quick)
