"""Benchmark 6: dynamics of human trees vs Pinocchio (see equipoise.bench.humans). Run: python benchmarks/bench_humans.py [--quick]"""

import sys

from equipoise.bench import run_benchmark

run_benchmark("humans", quick="--quick" in sys.argv).render()
