"""Benchmark 3: co-simulation cost per macro step (see equipoise.bench.cosim). Run: python benchmarks/bench_cosim.py [--quick]"""

import sys

from equipoise.bench import run_benchmark

run_benchmark("cosim", quick="--quick" in sys.argv).render()
