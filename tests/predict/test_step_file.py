"""The walking step as a problem file: contacts, periodicity, a guess and interpolated controls as keys."""

from pathlib import Path

import pytest
import yaml

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.problem import InvalidProblemError
from equipoise.prediction.solve import predict
from equipoise.prediction.spec import load_prediction
from equipoise.prediction.walk_task import step_problem, step_system

ROOT = Path(__file__).resolve().parents[2]
STEP = ROOT / "examples" / "predictions" / "human_step.yaml"


def test_problem_file_is_the_builtin_step():
    """examples/predictions/human_step.yaml states step_problem with the backpack: from one start both reach
    the same minimum to 1e-9 (the rows come in another order, so from a poor start IPOPT's paths may part;
    from a solved neighbour they do not)."""
    spec = load_prediction(STEP)
    built = step_problem(step_system(equipment="backpack"))
    assert spec.transcription.interpolate_controls and spec.problem.periodic.swap == built.periodic.swap
    assert spec.problem.periodic.shift == pytest.approx(built.periodic.shift, rel=1e-12)
    tr = HermiteSimpson(intervals=4, interpolate_controls=True)
    first = predict(spec.problem, transcription=tr, guess=spec.guess, explore=None)
    assert first.status == "success"
    a = predict(spec.problem, transcription=tr, guess=first.trajectory, explore=None)
    b = predict(built, transcription=tr, guess=first.trajectory, explore=None)
    assert a.status == b.status == "success"
    assert abs(a.objective - b.objective) <= 1e-9 * b.objective


def _variant(tmp_path, edit):
    doc = yaml.safe_load(STEP.read_text())
    doc["system"] = {"scenario": str(ROOT / "examples" / "scenarios" / "human_step_backpack.yaml")}
    edit(doc)
    path = tmp_path / "step.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["constraints"]["periodic"].update(swap=[["hip_r", "hip_x"]]),
     r"1 problem in prediction problem:\n  - constraints.periodic.swap\[0\]: no coordinate 'hip_x'$"),
    (lambda d: d["constraints"]["periodic"].update(shift={"pelvis_tz": 0.5}), "constraints.periodic.shift.pelvis_tz"),
    (lambda d: d["constraints"]["contacts"].update(sites=["heel_r", "nowhere"]), "nowhere"),
    (lambda d: d["constraints"]["site_heights"][2].update(times=[0.9]), "outside the horizon"),
    (lambda d: d["transcription"].update(kind="trapezoidal"), "interpolate_controls"),
    (lambda d: d["constraints"].pop("periodic"), "guess.kind"),
    (lambda d: d.update(guess={"kind": "file"}), "guess.file: required"),
    (lambda d: d.update(guess={"file": "missing.csv"}), "guess.file"),
    (lambda d: d["objectives"][2].update(coordinates=["pelvis_tz"]), "pelvis_tz"),
])
def test_bad_step_files_are_refused_naming_the_key(tmp_path, edit, message):
    path = _variant(tmp_path, edit)
    with pytest.raises(InvalidProblemError, match=message) as err:
        load_prediction(path)
    assert str(path) in str(err.value)


def test_a_guess_file_missing_a_coordinate_is_refused(tmp_path):
    from equipoise.results.trajectory import Trajectory
    import numpy as np

    Trajectory(np.array([0.0, 0.55]), {"pelvis_tx": np.zeros(2)}, {}, {}).to_csv(tmp_path / "g.csv")
    with pytest.raises(InvalidProblemError, match="guess.file: g.csv has no column for pelvis_ty"):
        load_prediction(_variant(tmp_path, lambda d: d.update(guess={"file": "g.csv"})))
