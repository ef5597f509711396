"""Benchmark 1: dynamics per call vs Pinocchio (see equipoise.bench.dynamics). Run: python benchmarks/bench_dynamics.py [--quick]"""

import sys

from equipoise.bench import run_benchmark

run_benchmark("dynamics", quick="--quick" in sys.argv).render()
