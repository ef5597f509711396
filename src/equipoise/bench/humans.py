"""Benchmark 6: forward and inverse dynamics of human trees, equipoise vs Pinocchio ``aba``/``rnea``.

Models: example-robot-data's ``human.urdf`` (36 revolute DOF through massless
links, imported by :func:`~equipoise.scenario.importer.load_model`; when the
``humans`` extra is installed), the 3D de Leva human on a floating base (32
coordinates) carrying a 15 kg backpack on 3D springs at ``back`` (35), and the
sagittal one with a 2D backpack (10).  The measurement is benchmark 1's
(:mod:`equipoise.bench.dynamics`): generated C (gcc -O1, the default flags) in a generated loop
against Pinocchio's ``aba``/``rnea`` in a C++ loop (-O3) over the same random
inputs, CPU-time medians of interleaved rounds, with the generated instruction
count, C size and build time (codegen + gcc, or a kernel-cache hit).
Targets: ≥ 3× Pinocchio, and a 36-DOF model built in < 60 s.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from equipoise.bench.common import BenchTable
from equipoise.bench.dynamics import COLUMNS, _measure_model, _opt, _peer
from equipoise.codegen.cache import find_compiler
from equipoise.equipment.types import PointMassSpring
from equipoise.model.description import Model
from equipoise.model.human import human
from equipoise.scenario.importer import shipped_human_urdf
from equipoise.system.assembly import assemble

TARGET_RATIO = 3.0
BUILD_LIMIT_S = 60.0


def human_urdf() -> Path | None:
    """example-robot-data's human.urdf, where the package is installed."""
    return shipped_human_urdf()


def benchmark_models(*, quick: bool = False) -> list[tuple[str, Model]]:
    sag = assemble(human(height=1.78, mass=75.0, sex="male"),
                   [PointMassSpring("pack", "back", mass=15.0, k=[3000.0, 3000.0], c=[60.0, 60.0], dims=2)])
    out = [("de Leva sagittal + backpack", sag.model)]
    if quick:
        return out
    body3d = human(height=1.78, mass=75.0, sex="male", plane="3d", base="floating")
    pack3d = assemble(body3d, [PointMassSpring("pack", "back", mass=15.0, k=[3000.0] * 3, c=[60.0] * 3)])
    out.append(("de Leva 3D floating + backpack", pack3d.model))
    path = human_urdf()
    if path is not None:
        from equipoise.scenario.importer import load_model

        out.append(("human.urdf (example-robot-data)", load_model(path)))
    return out


def run(*, quick: bool = False, build_peer: bool = True) -> BenchTable:
    """Benchmark 6 (``quick``: the sagittal model only, few inputs, one repeat)."""
    table = BenchTable("6. human trees: equipoise generated C vs Pinocchio aba/rnea (C++ loop)", COLUMNS)
    if find_compiler() is None:
        table.notes.append("no C compiler (or EQUIPOISE_COMPILE=0): nothing to benchmark")
        return table
    loop, peer_note = _peer(build_peer)
    table.notes.append(peer_note)
    if human_urdf() is None:
        table.notes.append("human.urdf: skipped (install the 'humans' extra: example-robot-data)")
    rng = np.random.default_rng(0)
    builds = []
    for label, model in benchmark_models(quick=quick):
        for row in _measure_model(model, loop, rng, quick=quick):
            t_ours, t_pin = row["ours"], row["pin"]
            ratio = None if t_pin is None else t_pin / t_ours
            met = "n/a" if ratio is None else ("yes" if ratio >= TARGET_RATIO else "no")
            table.add(label, model.nv, row["call"], t_ours, _opt(t_pin), _opt(ratio), row["vm"], row["pin_py"],
                      row["diff"], row["instr"], row["c_kb"], row["build_s"], f"≥ {TARGET_RATIO:g}×", met)
            builds.append((label, row["call"], row["build_s"]))
    slow = [b for b in builds if b[2] > BUILD_LIMIT_S]
    table.notes.append(f"build target < {BUILD_LIMIT_S:g} s per Function: "
                       + ("met on every row" if not slow else "missed on " + ", ".join(f"{c} of {m}" for m, c, _ in slow))
                       + "; a second run reads the kernel cache")
    table.notes.append(f"times: µs per call, CPU-time medians of interleaved rounds; load average at the end "
                       f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    return table
