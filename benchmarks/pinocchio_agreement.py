"""Measure how closely the equipoise kernel agrees with Pinocchio (the figures in docs/validation-kernel.md).

Runs every check of ``tests/validation/test_pinocchio.py`` and prints, per
quantity, the largest error relative to the quantity's scale (the measure the
tests hold to 1e-9; 1e-8 for the derivatives).

    PYTHONPATH=src python benchmarks/pinocchio_agreement.py
"""

from __future__ import annotations

import importlib.util
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    spec = importlib.util.spec_from_file_location("test_pinocchio", ROOT / "tests/validation/test_pinocchio.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    worst: dict[str, float] = defaultdict(float)
    check = mod.assert_close

    def recording(actual, expected, what, tol=mod.TOL):
        actual, expected = np.asarray(actual, float), np.asarray(expected, float)
        scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
        first, _, rest = what.partition(" ")
        key = (rest if rest.startswith("site") else f"site {rest}") if first in sites else what
        worst[key] = max(worst[key], float(np.max(np.abs(actual - expected), initial=0.0)) / scale)
        check(actual, expected, what, tol)

    sites = {s.name for m in mod.MODELS.values() for s in m.sites}
    mod.assert_close = recording
    for name in mod.MODELS:
        for seed in range(3):
            mod.test_mass_matrix_rnea_aba_energy(name, seed)
        for seed in range(2):
            mod.test_site_kinematics_and_jacobians(name, seed)
        mod.test_moving_base_against_free_flyer(name)
        mod.test_casadi_derivatives_against_pinocchio(name)
    print(f"{len(mod.MODELS)} models: {', '.join(mod.MODELS)}")
    print(f"{'quantity':<52} max |equipoise - pinocchio| / scale")
    for key, err in worst.items():
        print(f"{key:<52} {err:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
