"""Careless runs: silent wrong answers, names the writers refuse, runs too large to fit, motion files
that lie, and CLI options that were ignored.  Each test failed before its fix."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import equipoise.integrate.budget as budget
from equipoise.cases import get_case
from equipoise.cli import app
from equipoise.cli.common import UserError, preflight
from equipoise.errors import InputError, InvalidModelError, MotionFileError, TooLargeError
from equipoise.model.builders import planar_chain
from equipoise.prediction.mocap import read_motion
from equipoise.scenario.loader import load_scenario, scenario_from_dict
from equipoise.simulation.run import simulate
from equipoise.system.assembly import assemble

runner = CliRunner()


def _ok_exit(r, code):
    assert r.exit_code == code, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)


def chain(joint_names=("theta1", "theta2"), item="smd", name="arm"):
    return {"name": name, "horizon": {"t_end": 0.1, "dt": 0.01},
            "model": {"planar_chain": {"lengths": [1.0, 0.8], "masses": [1.0, 0.5], "joint_names": list(joint_names)}},
            "equipment": [{"type": "spring-mass-damper", "name": item, "site": "tip2", "mass": 0.2, "k": 100.0,
                           "c": 2.0}]}


# --- names --------------------------------------------------------------------------------------------
def test_joint_names_that_collide_with_derived_columns_are_refused():
    with pytest.raises(InvalidModelError, match="planar_chain.joint_names: the result column 'a_dot'"):
        scenario_from_dict(chain(("a", "a_dot")))


def test_contract_columns_refuse_a_collision_instead_of_dropping_a_column():
    primary = planar_chain([1.0, 0.8], [1.0, 0.5], joint_names=["a", "a_dot"])
    system = assemble(primary, [])
    with pytest.raises(InputError, match="'a_dot' would be written 2 times"):
        simulate(system, np.zeros(system.nx), t_end=0.02, dt=0.01, method="rk4")


@pytest.mark.parametrize("item", ["arm/pack", "a=b", "a,b"])
def test_names_a_writer_refuses_are_refused_by_the_loader(item):
    with pytest.raises(InvalidModelError, match="equipment\\[0\\].name"):
        scenario_from_dict(chain(item=item))


def test_a_model_named_by_its_file_is_checked_too(tmp_path):
    import yaml

    p = tmp_path / "a=b.yaml"
    doc = chain()
    del doc["name"]
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(InvalidModelError, match="give model.name"):
        load_scenario(p)


def test_preflight_refuses_before_anything_runs_or_is_written(tmp_path):
    primary = planar_chain([1.0], [1.0], joint_names=["x y"])
    with pytest.raises(UserError, match="whitespace"):
        preflight(None, tmp_path / "out", system=assemble(primary, []))
    assert not (tmp_path / "out").exists()


# --- energy balance -------------------------------------------------------------------------------------
def test_exploded_energy_balance_marks_a_fixed_step_run_inaccurate():
    c = get_case("one-link", "horizontal")
    bad = simulate(c.system, c.x0, t_end=3.0, dt=0.01, method="euler")
    assert bad.status == "inaccurate"
    (w,) = bad.meta["warnings"]
    assert f"{bad.meta['energy']['max_rel_balance_error']:.3g}" in w and "try dt <=" in w
    suggested = float(w.split("try dt <= ")[1].split(" s")[0])
    good = simulate(c.system, c.x0, t_end=3.0, dt=1e-3, method="rk4")
    assert good.status == "success" and "warnings" not in good.meta
    assert suggested < 0.01


def test_cli_prints_the_energy_warning(tmp_path):
    r = runner.invoke(app, ["simulate", "two-link-smd", "--method", "rk4", "--dt", "0.5", "--t-end", "1",
                            "--no-animation", "--out", str(tmp_path / "o")])
    _ok_exit(r, 0)
    assert "inaccurate" in r.output and "energy balance" in r.output
    html = (tmp_path / "o" / "report.html").read_text()
    assert "Warnings" in html and "status inaccurate" in html


def test_scenario_initial_angle_1e300_is_refused(tmp_path):
    doc = chain()
    doc["initial_state"] = {"q": {"theta1": 1e300}}
    with pytest.raises(InvalidModelError, match="theta1: implausible magnitude"):
        scenario_from_dict(doc)


# --- runs too large ---------------------------------------------------------------------------------------
def test_a_run_too_large_for_memory_is_refused_with_the_figure(monkeypatch):
    monkeypatch.setattr(budget, "available_memory", lambda: 2.0 * 2**30)
    c = get_case("two-link-smd", "horizontal")
    with pytest.raises(TooLargeError, match=r"90,000,001 samples needs about .* GiB .* 2 GiB available"):
        simulate(c.system, c.x0, t_end=0.09, dt=1e-9, method="rk4")


def test_a_small_run_does_not_read_the_memory_available(monkeypatch):
    """/proc/meminfo is read only for requests that could matter (it cost a short simulate more than its steps)."""
    def unavailable():
        raise AssertionError("read the available memory for a small request")

    monkeypatch.setattr(budget, "available_memory", unavailable)
    budget.check_memory(budget.SMALL_REQUEST, "a small run", hint="-")
    c = get_case("two-link-smd", "horizontal")
    simulate(c.system, c.x0, t_end=0.01, dt=1e-3, method="rk4")
    monkeypatch.setattr(budget, "available_memory", lambda: 0.0)
    with pytest.raises(TooLargeError):
        budget.check_memory(budget.SMALL_REQUEST + 1, "a larger run", hint="-")


def test_predict_with_a_billion_nodes_exits_2_at_once(tmp_path):
    r = runner.invoke(app, ["predict", "two-link-smd", "--nodes", "1000000000", "--out", str(tmp_path / "p")])
    _ok_exit(r, 2)
    assert "1,000,000,000 intervals needs about" in r.output
    assert not (tmp_path / "p").exists()


# --- motion files -----------------------------------------------------------------------------------------
def _sto(tmp_path, body: str, header: str = "inDegrees=no\n", name="m.sto"):
    p = tmp_path / name
    p.write_text(f"motion\nversion=1\n{header}endheader\n{body}")
    return p


def test_duplicate_column_labels_are_refused(tmp_path):
    p = _sto(tmp_path, "time\ttheta1\ttheta1\n0\t0\t1\n1\t0\t1\n")
    with pytest.raises(MotionFileError, match="more than once: theta1"):
        read_motion(p)
    c = tmp_path / "m.csv"
    c.write_text("time,theta1,theta1\n0,0,1\n1,0,1\n")
    with pytest.raises(MotionFileError, match="more than once: theta1"):
        read_motion(c)


def test_a_truncated_storage_file_is_refused(tmp_path):
    rows = "".join(f"{k * 0.01}\t{k * 0.001}\n" for k in range(40))
    p = _sto(tmp_path, "time\ttheta1\n" + rows, header="nRows=91\nnColumns=2\ninDegrees=no\n")
    with pytest.raises(MotionFileError, match="nRows=91 but the file has 40"):
        read_motion(p)


def test_missing_in_degrees_with_angles_past_2pi_is_refused(tmp_path):
    rows = "".join(f"{k * 0.1}\t{k * 30.0}\n" for k in range(6))
    data = read_motion(_sto(tmp_path, "time\ttheta1\n" + rows, header=""))
    with pytest.raises(MotionFileError, match="inDegrees"):
        data.values("theta1", [0.0, 0.2], rotational=True)
    assert np.allclose(data.values("theta1", [0.2], rotational=False), 60.0)  # a translation is metres
    small = read_motion(_sto(tmp_path, "time\ttheta1\n0\t0.1\n1\t0.2\n", header="", name="s.sto"))
    assert np.allclose(small.values("theta1", [1.0], rotational=True), 0.2)


def test_motion_errors_name_the_line_with_blank_lines_counted(tmp_path):
    c = tmp_path / "m.csv"
    c.write_text("time,theta1\n\n0,0\n\n0.1,0\n0.1,1\n")
    with pytest.raises(MotionFileError, match=r"m.csv:6: time 0.1 s is not increasing"):
        read_motion(c)
    c.write_text("time,theta1\n0,0\n\n\n0.1,nan\n0.2,0\n")
    data = read_motion(c)
    with pytest.raises(MotionFileError, match=r"m.csv:5: column 'theta1' is not a finite number"):
        data.values("theta1", [0.05], rotational=True)
    p = _sto(tmp_path, "time\ttheta1\n0\t0\n\n0\t1\n")
    with pytest.raises(MotionFileError, match=r"m.sto:8: time 0 s is not increasing"):
        read_motion(p)


@pytest.mark.parametrize("suffix", [".sto", ".csv"])
def test_a_binary_motion_file_is_named(tmp_path, suffix):
    p = tmp_path / f"bin{suffix}"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00" * 10)
    with pytest.raises(MotionFileError, match=f"bin\\{suffix}"):
        read_motion(p)


# --- options that were ignored or unbounded -------------------------------------------------------------
@pytest.mark.parametrize("args,fragment", [
    (["simulate", "two-link-smd", "--method", "cosim", "--scheme", "implicit", "--ordering", "gauss-seidel"],
     "--ordering applies to zoh and extrapolate"),
    (["simulate", "two-link-smd", "--method", "cosim", "--substeps", "100000000"], "--substeps must be between"),
    (["predict-sweep", "--masses", ""], "Invalid value for '--masses'"),
    (["predict-sweep", "--stiffness", "0"], "must be finite and > 0"),
])
def test_options_that_were_ignored_are_refused(tmp_path, args, fragment):
    r = runner.invoke(app, [*args, "--out", str(tmp_path / "o")])
    _ok_exit(r, 2)
    assert fragment in r.output.replace("\n", " ")
    assert not (tmp_path / "o").exists()


def test_static_equilibrium_without_stiffness_is_a_clear_error():
    from equipoise.prediction.problem import static_equilibrium

    from equipoise.equipment import SpringMassDamper

    c = get_case("two-link-smd", "vertical")
    system = assemble(c.system.primary, [SpringMassDamper("smd", "tip2", mass=0.2, k=0.0, c=1.0)])
    with pytest.raises(InputError, match="no equilibrium found.*neither a spring"):
        static_equilibrium(system, [0.3, 0.2])
