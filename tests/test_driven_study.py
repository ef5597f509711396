"""The §3.4/§3.5 studies and the ``equipoise study`` command line.

Short horizons and steps keep this fast; the measured orders are checked loosely here (the tight
order checks are in test_driven_secondary/primary).  Files are checked for their column contract.
"""

import csv

import numpy as np
import pytest
from typer.main import get_command
from typer.testing import CliRunner

from equipoise.cases import get_case
from equipoise.cli import app
from equipoise.cli.study_cmd import expand_multi_values
from equipoise.studies import study_primary, study_secondary, write_study
from equipoise.results import Trajectory
from equipoise.results.compare import ERRORS_CSV_COLUMNS, compare, fit_orders

runner = CliRunner()


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_error_rows_and_fitted_order_on_known_data():
    """Errors e = C dt^p are fitted back to p exactly; max and RMS follow their definitions."""
    t = np.linspace(0.0, 1.0, 5)
    ref = Trajectory(t, {"x": np.zeros(5)})
    res = Trajectory(t, {"x": np.array([0.0, 3.0, -4.0, 0.0, 0.0])})
    (row,) = compare(res, ref, ["x"]).rows(method="s", dt=0.25)
    assert row["max_abs_error"] == 4.0 and row["rms_error"] == pytest.approx(np.sqrt(25 / 5))
    rows = [{"case": "", "dt": d, "method": "s", "quantity": "x", "max_abs_error": 7 * d**3, "rms_error": 0.0}
            for d in (0.1, 0.05, 0.025)]
    (o,) = fit_orders(rows)
    assert o["fitted_order"] == pytest.approx(3.0, abs=1e-12)
    assert o["orders_between_steps"] == pytest.approx([3.0, 3.0], abs=1e-12)


def test_study_secondary_writes_errors_in_the_trajectory_column_names(tmp_path):
    c = get_case("two-link-smd", "horizontal")
    res = study_secondary(c.system, c.x0, t_end=0.6, dts=[0.004, 0.002], label="horizontal")
    assert res.quantities == ("smd.r", "smd.r_dot", "smd.r_ddot", "smd.Fx", "smd.Fy", "smd.Mz")
    # frozen first order, integrated fourth (loose bounds on two steps of a short run)
    assert 0.8 < res.order("frozen", "smd.r") < 1.3
    assert res.order("integrated", "smd.r") > 3.3
    files = write_study(res, tmp_path)
    rows = _rows(files["errors"])
    assert tuple(rows[0]) == ERRORS_CSV_COLUMNS  # the one errors.csv schema
    assert {r["case"] for r in rows} == {"horizontal"}
    assert len(rows) == 2 * 2 * 6
    assert {r["quantity"] for r in rows} == set(res.quantities)
    for name in ("orders.csv", "summary.json", "convergence.png", "secondary_dt0.004.png", "secondary_dt0.002.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_study_primary_defaults_to_every_method():
    c = get_case("two-link-smd", "intermediate")
    res = study_primary(c.system, c.x0, t_end=0.5, dts=[0.01, 0.005])
    assert res.meta["solvers"] == ["euler", "heun", "rk3", "rk4"]
    assert res.quantities[:3] == ("theta1", "theta1_dot", "theta1_ddot")
    for s, p in (("heun", 2), ("rk3", 3), ("rk4", 4)):
        assert abs(res.order(s, "theta1") - p) < 0.4, s


def test_list_values_after_one_flag_expand_like_repeated_flags():
    sec = get_command(app).commands["study"].commands["secondary"]
    args = ["two-link-smd", "--dt", "0.01", "0.001", "--solver", "frozen", "integrated", "--out", "x"]
    assert expand_multi_values(sec, args) == ["two-link-smd", "--dt", "0.01", "--dt", "0.001", "--solver",
                                              "frozen", "--solver", "integrated", "--out", "x"]
    # commas: the same as a list
    assert expand_multi_values(sec, ["--dt", "0.01,0.001", "--solver=frozen,integrated", "x"]) == [
        "--dt", "0.01", "--dt", "0.001", "--solver", "frozen", "--solver", "integrated", "x"]
    assert expand_multi_values(sec, ["--dt", "0.01", "0.02,0.03"]) == ["--dt", "0.01", "--dt", "0.02", "--dt", "0.03"]
    # a positional after the list is not swallowed; '=' forms and repeated flags pass through
    assert expand_multi_values(sec, ["--dt=0.01", "0.02", "two-link-smd"]) == ["--dt=0.01", "--dt", "0.02",
                                                                               "two-link-smd"]
    assert expand_multi_values(sec, ["--solver", "frozen", "two-link-smd"]) == ["--solver", "frozen",
                                                                                "two-link-smd"]


def test_cli_study_secondary_both_spellings(tmp_path):
    listed = runner.invoke(app, ["study", "secondary", "two-link-smd", "--case", "horizontal", "--t-end", "0.3",
                                 "--dt", "0.01", "0.005", "--solver", "frozen", "integrated",
                                 "--out", str(tmp_path / "a")])
    assert listed.exit_code == 0, listed.output
    repeated = runner.invoke(app, ["study", "secondary", "two-link-smd", "--case", "horizontal", "--t-end", "0.3",
                                   "--dt", "0.01", "--dt", "0.005", "--no-plots", "--out", str(tmp_path / "b")])
    assert repeated.exit_code == 0, repeated.output
    a, b = _rows(tmp_path / "a" / "errors.csv"), _rows(tmp_path / "b" / "errors.csv")
    assert a == b and len(a) == 2 * 2 * 6
    assert "smd.r_ddot" in listed.output and (tmp_path / "a" / "convergence.png").exists()
    assert not (tmp_path / "b" / "convergence.png").exists()
    assert (tmp_path / "a" / "report.html").is_file() and (tmp_path / "b" / "report.html").is_file()


def test_cli_study_errors_are_messages(tmp_path):
    bad = runner.invoke(app, ["study", "secondary", "two-link-smd", "--dt", "-0.01", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "must be finite and > 0" in bad.output
    bad = runner.invoke(app, ["study", "primary", "two-link-smd", "--solver", "frozen", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "'frozen' is not one of" in " ".join(bad.output.split())  # typer's own check
    bad = runner.invoke(app, ["study", "secondary", "no-such-case", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "unknown case" in bad.output


def test_study_secondary_with_other_equipment_defaults_to_integrated():
    from equipoise import Pendulum, assemble, planar_chain

    system = assemble(planar_chain([0.7, 0.5], [1.0, 0.8]), [Pendulum("pend", "tip2", mass=0.4, length=0.3)])
    x0 = system.initial_state([-0.3, 0.4])
    res = study_secondary(system, x0, t_end=0.2, dts=[0.01, 0.005])
    assert res.meta["solvers"] == ["integrated"]
    assert res.order("integrated", "pend.phi") > 3.3
    with pytest.raises(ValueError, match="spring-mass-damper only"):
        study_secondary(system, x0, t_end=0.2, dts=[0.01], solvers=["frozen"])


def test_study_primary_order_leaves_out_the_reference_floor(tmp_path):
    """RK4 at 0.01, 0.001, 0.0001 s: its last θ1 error (≈1.5e-12 rad) is the reference's own; fitted over
    all three steps the slope is 3.06, above the floor it is 3.95.  The table marks it and says why."""
    r = runner.invoke(app, ["study", "primary", "two-link-smd", "--case", "horizontal", "--solver", "rk4",
                            "--no-plots", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    orders = {o["quantity"]: o for o in _rows(tmp_path / "orders.csv")}
    assert abs(float(orders["theta1"]["fitted_order"]) - 4.0) < 0.1
    assert orders["theta1"]["steps_at_floor"] == "1" and orders["theta1"]["steps_fitted"] == "2"
    text = " ".join(r.output.split())
    assert "3.95*" in text and "at the reference's own error floor" in text
    import json

    s = json.loads((tmp_path / "summary.json").read_text())
    assert 1e-13 < s["error_floor"]["theta1"] < 1e-10


def test_error_floor_is_never_below_round_off():
    """The vertical case hangs at rest: θ1 of the reference and of its loosened copy differ by round-off
    only, which must not pass for a floor (a fit through errors of 4e-16 is no order)."""
    from equipoise.studies.reference import error_floor

    c = get_case("two-link-smd", "vertical")
    ref = study_primary(c.system, c.x0, t_end=0.2, dts=[0.01]).references[0.01]
    floors = error_floor(c.system, c.x0, ref, ["theta1", "smd.r"], t_end=0.2, dt=0.01, rtol=1e-14, atol=1e-16)
    assert floors["theta1"] >= 100 * np.finfo(float).eps * np.pi / 2
    assert floors["smd.r"] < 1e-12  # r moves: its floor is the measured one, still tiny
