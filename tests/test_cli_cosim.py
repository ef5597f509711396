"""``simulate --method cosim``, ``study cosim`` and ``study stability`` on disk (short horizons)."""

import csv
import json

import numpy as np
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.results import Trajectory

runner = CliRunner()


def test_simulate_cosim_writes_the_monolithic_files(tmp_path):
    mono, co = tmp_path / "mono", tmp_path / "co"
    base = ["simulate", "two-link-smd", "--case", "horizontal", "--t-end", "0.2", "--no-animation"]
    assert runner.invoke(app, base + ["--out", str(mono)]).exit_code == 0
    r = runner.invoke(app, base + ["--method", "cosim", "--scheme", "implicit", "--dt", "0.001", "--out", str(co)])
    assert r.exit_code == 0, r.output
    a, b = Trajectory.from_csv(mono / "trajectory.csv"), Trajectory.from_csv(co / "trajectory.csv")
    assert a.names == b.names and np.array_equal(a.time, b.time)
    # implicit (p = 3) at 1 ms is within 1e-8 rad of the reference over 0.2 s
    assert np.max(np.abs(a["theta1"] - b["theta1"])) < 1e-8
    s = json.loads((co / "summary.json").read_text())
    assert s["options"]["method"] == "cosim" and s["solver"]["scheme"] == "implicit3-c1"
    assert {"interface_residual", "energy_error_per_step", "energy_balance_error"} <= set(s["coupling"])
    steps = Trajectory.from_csv(co / "coupling.csv")
    assert steps.names == ["interface_residual", "energy_balance_error", "energy_error_increment"]
    assert len(steps) == len(b)


def test_simulate_cosim_divergence_exits_1_and_writes_nothing(tmp_path):
    out = tmp_path / "x"
    r = runner.invoke(app, ["simulate", "two-link-smd", "--method", "cosim", "--scheme", "extrapolate1",
                            "--t-end", "0.2", "--no-animation", "--out", str(out)])
    assert r.exit_code == 1 and "diverged" in r.output and "implicit" in r.output
    assert "Traceback" not in r.output and not out.exists()


def test_simulate_cosim_bad_scheme_is_a_user_error(tmp_path):
    r = runner.invoke(app, ["simulate", "two-link-smd", "--method", "cosim", "--scheme", "magic",
                            "--out", str(tmp_path / "y")])
    assert r.exit_code == 2 and "unknown scheme" in r.output


def test_study_cosim_writes_errors_and_figures(tmp_path):
    out = tmp_path / "study"
    r = runner.invoke(app, ["study", "cosim", "two-link-smd", "--case", "intermediate", "--scheme", "zoh",
                            "extrapolate1", "implicit", "--dt", "0.01", "0.005", "--t-end", "0.2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert (out / "report.html").is_file()  # every study writes its report
    with open(out / "errors.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert set(("scheme", "dt", "quantity", "max_abs_error", "rms_error")) <= set(rows[0])
    assert {r["scheme"] for r in rows} == {"zoh-jacobi", "implicit3-c1"}  # extrapolate1 diverges here
    assert {float(r["dt"]) for r in rows} == {0.01, 0.005}
    with open(out / "failures.csv", newline="") as fh:
        fails = list(csv.DictReader(fh))
    assert {f["scheme"] for f in fails} == {"extrapolate1-jacobi"} and len(fails) == 2
    for name in ("comparison_dt0.01.png", "convergence_theta1.png", "error_time_dt0.005.png"):
        assert (out / name).stat().st_size > 1000
    s = json.loads((out / "summary.json").read_text())
    order = s["runs"]["two-link-smd (intermediate)"]["orders"]["zoh-jacobi"]["theta1"]
    assert 0.7 < order < 1.4


def test_study_stability_tiny(tmp_path):
    out = tmp_path / "stab"
    r = runner.invoke(app, ["study", "stability", "--scheme", "zoh", "implicit", "--mass-ratio", "2.5", "--k", "1e4",
                            "--steps", "50", "--iterations", "2", "--h-min", "1e-4", "--h-max", "0.01", "--out",
                            str(out), "--no-plots"])
    assert r.exit_code == 0, r.output
    with open(out / "stability.csv", newline="") as fh:
        rows = {r["scheme"]: float(r["H_max"]) for r in csv.DictReader(fh)}
    # heavy equipment (added-mass ratio ≈ 8): zoh is unstable at every step, implicit up to the cap
    assert rows["zoh-jacobi"] == 0.0 and rows["implicit3-c1"] == 0.01 and "monolithic-rk4" in rows


def test_stability_study_refuses_non_positive_mass_ratio_or_stiffness(tmp_path):
    r = runner.invoke(app, ["study", "stability", "--mass-ratio", "-1", "--k", "0", "--out", str(tmp_path)])
    assert r.exit_code == 2
    text = " ".join(r.output.split())  # rich wraps long lines at the terminal width
    assert "--mass-ratio -1" in text and "--k 0" in text
