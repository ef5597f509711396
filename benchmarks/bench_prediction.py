"""Benchmark 5: prediction solve times (see equipoise.bench.prediction). Run: python benchmarks/bench_prediction.py [--quick]"""

import sys

from equipoise.bench import run_benchmark

run_benchmark("prediction", quick="--quick" in sys.argv).render()
