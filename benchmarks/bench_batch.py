"""Benchmark 4: batch throughput (see equipoise.bench.batch). Run: python benchmarks/bench_batch.py [--quick]"""

import sys

from equipoise.bench import run_benchmark

run_benchmark("batch", quick="--quick" in sys.argv).render()
