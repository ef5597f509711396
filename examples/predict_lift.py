"""Predictive dynamics: lift the arm carrying its equipment, simultaneous against staggered.

The problem comes from a file (examples/predictions/lift.yaml); four starts
find both local minima (the elbow folds one way or the other) and keep the
better; the staggered scheme, exchanging equipment states, then converges to
its own fixed point, which costs more effort than the coupled optimum.
"""

from pathlib import Path

from equipoise.prediction import Staggered, predict
from equipoise.prediction.spec import load_prediction

spec = load_prediction(Path(__file__).parent / "predictions" / "lift.yaml")
coupled = predict(spec.problem, transcription=spec.transcription, starts=spec.starts, perturbation=1.0)
print(f"simultaneous: effort {coupled.objective:.2f} N²m²s in {coupled.wall_time_s:.2f} s; starts found "
      + ", ".join(f"{s.objective:.2f}" for s in coupled.starts))

staggered = predict(spec.problem, transcription=spec.transcription, guess=coupled.trajectory,
                    coupling=Staggered(exchange="state", relaxation="aitken"))
print(f"staggered (state exchange, Aitken): effort {staggered.objective:.2f} after "
      f"{staggered.coupling_iterations} coupling iterations; gap {staggered.objective - coupled.objective:+.2f}")
assert staggered.objective > coupled.objective  # a fixed point is not the coupled optimum

tau = coupled.trajectory["tau_theta1"]
print(f"peak shoulder torque {abs(tau).max():.1f} N·m (limit 60), final smd.r {coupled.trajectory['smd.r'][-1]:.4f} m")
