"""Benchmark 2: whole run vs mujoco.rollout (see equipoise.bench.rollout). Run: python benchmarks/bench_rollout.py [--quick]"""

import sys

from equipoise.bench import run_benchmark

run_benchmark("rollout", quick="--quick" in sys.argv).render()
