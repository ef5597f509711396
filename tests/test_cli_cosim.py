"""``simulate --method cosim``, ``study cosim`` and ``study stability`` on disk (short horizons)."""

import csv
import json

import numpy as np
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.results import Trajectory
from equipoise.results.compare import ERRORS_CSV_COLUMNS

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


def test_simulate_cosim_ecco_writes_the_energy_residual(tmp_path):
    out = tmp_path / "ecco"
    r = runner.invoke(app, ["simulate", "two-link-smd", "--case", "horizontal", "--t-end", "0.2", "--no-animation",
                            "--method", "cosim", "--step-control", "ecco", "--energy-rtol", "1e-5", "--dt", "0.001",
                            "--equipment-dt", "0.0005", "--dt-max", "0.002", "--output-dt", "0.01", "--out", str(out)])
    assert r.exit_code == 0, r.output
    steps = Trajectory.from_csv(out / "coupling.csv")
    assert {"energy_residual", "energy_residual_ratio", "macro_step"} <= set(steps.names)
    assert np.isclose(steps.time[-1], 0.2) and len(Trajectory.from_csv(out / "trajectory.csv")) == 21
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["step_control"]["rtol"] == 1e-5 and s["solver"]["equipment"]["substeps"] == 4
    assert (out / "energy_residual.png").stat().st_size > 1000


def test_simulate_cosim_ecco_options_are_checked(tmp_path):
    base = ["simulate", "two-link-smd", "--t-end", "0.1", "--no-animation", "--out", str(tmp_path / "z")]
    for extra, words in ((["--method", "cosim", "--dt-max", "0.01"], "--step-control ecco"),
                         (["--dt-min", "0.01"], "--method cosim only"),
                         (["--method", "cosim", "--step-control", "ecco", "--energy-rtol", "-1"], "--energy-rtol"),
                         (["--method", "cosim", "--substeps", "2", "--equipment-dt", "1e-4"], "not both"),
                         (["--method", "cosim", "--step-control", "ecco", "--equipment-dt", "1e-4"], "--dt-max")):
        r = runner.invoke(app, base + extra)
        assert r.exit_code == 2 and words in r.output, (extra, r.output)
    assert not (tmp_path / "z").exists()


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
    assert tuple(rows[0]) == ERRORS_CSV_COLUMNS  # the one schema, as the driven studies write it
    assert {r["method"] for r in rows} == {"zoh-jacobi", "implicit3-c1"}  # extrapolate1 diverges here
    assert {r["case"] for r in rows} == {"two-link-smd (intermediate)"}
    assert {float(r["dt"]) for r in rows} == {0.01, 0.005}
    with open(out / "failures.csv", newline="") as fh:
        fails = list(csv.DictReader(fh))
    assert {f["method"] for f in fails} == {"extrapolate1-jacobi"} and len(fails) == 2
    with open(out / "orders.csv", newline="") as fh:
        orders = {(o["method"], o["quantity"]): o for o in csv.DictReader(fh)}
    assert 0.7 < float(orders[("zoh-jacobi", "theta1")]["fitted_order"]) < 1.4
    for name in ("comparison_dt0.01.png", "convergence.png", "error_time_dt0.005.png"):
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
    # each result is printed once, in the table (progress goes to stderr, as a bar)
    out_lines = r.stdout.splitlines()
    for label in ("zoh-jacobi", "implicit3-c1", "monolithic-rk4"):
        assert sum(label in ln for ln in out_lines) == 1, r.stdout
    assert "mass ratio 2.5, k" not in r.stdout


def test_stability_study_refuses_non_positive_mass_ratio_or_stiffness(tmp_path):
    r = runner.invoke(app, ["study", "stability", "--mass-ratio", "-1", "--k", "0", "--out", str(tmp_path)])
    assert r.exit_code == 2
    text = " ".join(r.output.split())  # rich wraps long lines at the terminal width
    assert "--mass-ratio -1" in text and "--k 0" in text


def _run80(*args):
    """The CLI in a fresh process at 80 columns: (stdout lines, stdout)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "COLUMNS": "80"}
    p = subprocess.run([sys.executable, "-m", "equipoise", *args], capture_output=True, text=True, env=env,
                       stdin=subprocess.DEVNULL, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout.splitlines(), p.stdout


def test_tables_fit_80_columns_with_their_names_and_units_whole(tmp_path):
    lines, text = _run80("demo", "--no-animation", "--out", str(tmp_path / "demo"))
    table = [ln for ln in lines if "report:" not in ln and "results:" not in ln]
    assert max(map(len, table)) <= 80
    for word in ("intermediate", "horizontal", "θ1(3 s)", "[rad]", "[m]", "[N]", "[J]", "[s]"):
        assert word in text, word
    lines, text = _run80("study", "cosim", "two-link-smd", "--case", "intermediate", "--scheme", "zoh-gauss-seidel",
                         "extrapolate2-gauss-seidel", "--dt", "0.01", "0.005", "--t-end", "0.1", "--no-plots",
                         "--out", str(tmp_path / "cosim"))
    assert max(len(ln) for ln in lines if not ln.startswith(("wrote", "report:"))) <= 80
    for word in ("zoh-gauss-seidel", "extrapolate2-gauss-seidel", "H [s]", "theta1", "smd.r"):
        assert word in text, word
    assert "…" not in text
    lines, text = _run80("study", "stability", "--scheme", "zoh", "extrapolate3-gauss-seidel", "iterate3-aitken",
                         "implicit", "--mass-ratio", "0.01", "0.1", "0.25", "1", "10", "--k", "1e4", "--steps", "5",
                         "--iterations", "1", "--h-min", "1e-3", "--h-max", "0.01", "--no-plots",
                         "--out", str(tmp_path / "stab"))
    assert max(len(ln) for ln in lines if not ln.startswith(("wrote", "report:"))) <= 80
    for word in ("extrapolate3-gauss-seidel", "iterate3-aitken", "monolithic-rk4", "H [s]"):
        assert word in text, word
    assert "…" not in text
