"""Make the example marker files: the two-link arm's swing (with its spring-mass-damper), markers on its tips.

The motion is the reference simulation of ``two-link-smd`` (released at θ1 = −π/4) over 1 s; the
markers ``tip1`` and ``tip2`` are the arm's sites, sampled at 100 Hz, with 1 mm of Gaussian noise
(seeded) on each axis, and ``tip1`` not seen from 0.40 s to 0.49 s.  ``swing.trc`` (millimetres)
and ``swing.c3d`` hold the same markers; ``swing_truth.csv`` the simulated angles.

    python examples/markers/make_markers.py [OUT_DIR]      # default: this folder
    equipoise ik examples/markers/swing.c3d --model two-link-smd --out out/ik
"""

import sys
from pathlib import Path

import numpy as np

import equipoise as eq
from equipoise.dynamics.kinematics import site_kinematics
from equipoise.results.markers import MarkerData, write_c3d, write_trc

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
case = eq.get_case("two-link-smd", "intermediate")
rate = 100.0
run = eq.simulate(case.system, case.x0, t_end=1.0, dt=1.0 / rate)
arm = case.system.primary
q = np.column_stack([run[c] for c in arm.coordinate_names])
names = ("tip1", "tip2")
pos = np.array([[np.array(site_kinematics(arm, s, qk).p_WS).reshape(3) for s in names] for qk in q])
rng = np.random.default_rng(2026)
pos = pos + rng.normal(0.0, 1e-3, pos.shape)
pos[40:50, 0] = np.nan
markers = MarkerData(run.time, names, pos, rate)
out.mkdir(parents=True, exist_ok=True)
write_trc(markers, out / "swing.trc", units="mm")
write_c3d(markers, out / "swing.c3d")
eq.Trajectory(run.time, {c: run[c] for c in arm.coordinate_names}, {c: "rad" for c in arm.coordinate_names},
              {"source": "equipoise simulate two-link-smd (intermediate), 1 s"}).to_csv(out / "swing_truth.csv")
print(f"wrote {out}/swing.trc, swing.c3d, swing_truth.csv: {markers.n_frames} frames, markers {', '.join(names)}")
