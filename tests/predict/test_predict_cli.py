"""``equipoise predict`` and ``predict-sweep`` end to end, on small grids."""

import json

from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.results import Trajectory

runner = CliRunner()


def test_predict_free_fall_writes_solution_summary_and_plots(tmp_path):
    out = tmp_path / "ff"
    res = runner.invoke(app, ["predict", "two-link-smd", "--case", "vertical", "--nodes", "30", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    for key in ("status", "objective", "constraint_violation", "iterations", "wall_time_s"):
        assert key in summary
    assert summary["status"] == "success"
    dev = summary["deviations_from_reference"]
    assert dev["max_abs_theta_error_rad"] < 1e-9 and dev["max_abs_tau_Nm"] < 1e-9  # vertical: rest
    assert (out / "report.html").is_file()  # every predict run writes its report
    sol = Trajectory.from_csv(out / "trajectory.csv")
    for col in ("theta1", "theta1_dot", "theta1_ddot", "smd.r", "smd.r_dot", "smd.Fx", "smd.Mz",
                "tau_theta1", "tau_theta2"):
        assert col in sol
    assert len(sol) == 61
    for png in ("theta.png", "theta_dot.png", "equipment.png", "reaction_force.png", "tau.png"):
        assert (out / png).stat().st_size > 1000


def test_predict_problem_file_and_staggered(tmp_path):
    f = tmp_path / "lift.yaml"
    f.write_text("system: {case: two-link-smd}\nhorizon: 0.9\nobjectives: [{kind: effort}]\n"
                 "constraints:\n  initial: {q: {theta1: -1.5707963267948966, theta2: 0.0},"
                 " v: {theta1: 0.0, theta2: 0.0}}\n"
                 "  final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}\n"
                 "  equipment_initial: equilibrium\ntranscription: {kind: hermite-simpson, intervals: 20}\n")
    out = tmp_path / "lift"
    res = runner.invoke(app, ["predict", str(f), "--coupling", "staggered", "--exchange", "state", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coupling"] == "staggered" and summary["coupling_iterations"] >= 2
    assert "deviations_from_reference" not in summary


def test_user_errors_exit_2(tmp_path):
    res = runner.invoke(app, ["predict", "two-link-smd", "--transcription", "spline", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "spline" in res.output
    res = runner.invoke(app, ["predict", "two-link-smd", "--task", "lift", "--objective", "track"])
    assert res.exit_code == 2
    # the lift always starts hanging: a --case would be ignored, so it is refused before anything is solved
    res = runner.invoke(app, ["predict", "two-link-smd", "--task", "lift", "--case", "horizontal",
                              "--out", str(tmp_path / "l")])
    assert res.exit_code == 2 and "--case" in res.output and not (tmp_path / "l").exists(), res.output


def test_predict_sweep_small(tmp_path):
    res = runner.invoke(app, ["predict-sweep", "--masses", "0.2", "--stiffness", "1e3", "--nodes", "20",
                              "--starts", "2", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    rows = json.loads((tmp_path / "sweep.json").read_text())
    assert len(rows) == 1 + 2 * 3 and rows[0]["coupling"] == "simultaneous" and rows[0]["converged"]
    assert {r["coupling"] for r in rows[1:]} == {f"staggered/{e}/{r}" for e in ("wrench", "state")
                                                 for r in ("none", "fixed", "aitken")}


_LIFT = ("system: {case: two-link-smd}\nhorizon: 0.9\nobjectives: [{kind: effort}]\n"
         "constraints:\n  initial: {q: {theta1: -1.5707963267948966, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}\n"
         "  final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}\n"
         "  equipment_initial: equilibrium\ntranscription: {kind: hermite-simpson, intervals: 20}\n")


def test_problem_file_solver_options_are_used(tmp_path):
    """The file's ``solver: {max_iter: 3}`` reaches IPOPT: the lift (16 iterations unbounded) stops there and
    the run fails (exit 1, no solution written) instead of solving with the defaults."""
    f = tmp_path / "lift.yaml"
    f.write_text(_LIFT + "solver: {max_iter: 3}\n")
    out = tmp_path / "out"
    res = runner.invoke(app, ["predict", str(f), "--out", str(out)])
    assert res.exit_code == 1, res.output
    assert "Maximum_Iterations_Exceeded" in res.output and not (out / "trajectory.csv").exists()


def test_infeasible_problem_exits_1_without_traceback(tmp_path):
    """Torque limits of 0.5 N·m cannot lift the arm: IPOPT's status is reported in one message, exit 1."""
    f = tmp_path / "lift.yaml"
    f.write_text(_LIFT.replace("  equipment_initial", "  torque_limits: {theta1: 0.5, theta2: 0.5}\n"
                               "  equipment_initial"))
    out = tmp_path / "out"
    res = runner.invoke(app, ["predict", str(f), "--out", str(out)])
    assert res.exit_code == 1 and isinstance(res.exception, (SystemExit, type(None))), (res.output, res.exception)
    assert "Infeasible_Problem_Detected" in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_starts_or_nodes_below_one_are_user_errors(tmp_path):
    """``--starts 0`` and ``--intervals 0`` were read as 'not given' (defaults used, exit 0); they are errors.
    ``--nodes`` is an alias of ``--intervals``; the message names the option's own name."""
    for opt, named in (("--starts", "--starts"), ("--intervals", "--intervals"), ("--nodes", "--intervals")):
        res = runner.invoke(app, ["predict", "two-link-smd", opt, "0", "--out", str(tmp_path / "s")])
        assert res.exit_code == 2 and named in res.output and not (tmp_path / "s").exists(), (opt, res.output)


def test_nodes_override_a_problem_files_grid(tmp_path):
    """``--nodes`` alone re-grids the file's own transcription (it failed as "unknown --transcription 'None'")."""
    f = tmp_path / "lift.yaml"
    f.write_text(_LIFT)
    out = tmp_path / "out"
    res = runner.invoke(app, ["predict", str(f), "--nodes", "12", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["layout"].startswith("hermite-simpson, N = 12:")


def test_predict_sweep_lists_are_space_separated_like_study(monkeypatch, tmp_path):
    """--masses 0.2 0.5 (as `study --dt 0.01 0.001`), repeated flags and commas all read the same list."""
    import equipoise.cli.predict_cmd as predict_cmd

    seen = []
    monkeypatch.setattr(predict_cmd, "run_sweep", lambda **kw: seen.append((kw["masses"], kw["stiffnesses"])))
    for args in (["--masses", "0.2", "0.5", "--stiffness", "1e3", "1e4"],
                 ["--masses", "0.2", "--masses", "0.5", "--stiffness", "1e3", "--stiffness", "1e4"],
                 ["--masses", "0.2,0.5", "--stiffness=1e3,1e4"]):
        res = runner.invoke(app, ["predict-sweep", *args, "--out", str(tmp_path)])
        assert res.exit_code == 0, res.output
    assert [(list(m), list(k)) for m, k in seen] == [([0.2, 0.5], [1e3, 1e4])] * 3
    res = runner.invoke(app, ["predict-sweep", "--masses", "heavy", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "Invalid value for '--masses'" in " ".join(res.output.split())  # typer's check


def test_intervals_sets_the_grid_and_nodes_is_its_alias(tmp_path):
    """``--intervals`` counts intervals (the grid has intervals + 1 nodes); ``--nodes`` still means the same."""
    f = tmp_path / "lift.yaml"
    f.write_text(_LIFT)
    for opt in ("--intervals", "--nodes"):
        out = tmp_path / opt.strip("-")
        res = runner.invoke(app, ["predict", str(f), opt, "10", "--out", str(out)])
        assert res.exit_code == 0, res.output
        assert json.loads((out / "summary.json").read_text())["layout"].startswith("hermite-simpson, N = 10:")
    res = runner.invoke(app, ["predict", "--help"])
    assert "--intervals" in res.output


def test_predict_lift_summary_lists_the_local_minima(tmp_path):
    """At 100 intervals a lone interpolated start finds the worse basin (J ≈ 171.2); the default does not."""
    out = tmp_path / "lift"
    res = runner.invoke(app, ["predict", "two-link-smd", "--task", "lift", "--nodes", "100", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert abs(summary["objective"] - 141.2055) < 1e-3
    assert summary["local_minima"][0]["objective"] == summary["objective"]
    assert [round(m["objective"], 1) for m in summary["exploration"]["minima"]] == [141.2, 171.2]
    assert "local minima" in res.output
    timing = summary["timing"]  # IPOPT's split: function evaluations within the solve
    assert 0 < timing["evaluations_wall_s"] <= timing["nlp_solve_wall_s"]
    assert {"hess_l", "jac_g"} <= set(timing["evaluations_wall_s_by_function"])


def test_predict_no_explore_is_the_single_interpolated_start(tmp_path):
    out = tmp_path / "lift"
    res = runner.invoke(app, ["predict", "two-link-smd", "--task", "lift", "--nodes", "100", "--no-explore",
                              "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exploration"] is None and abs(summary["objective"] - 171.19) < 0.01
