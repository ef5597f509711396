"""Torques as a function of time (signals, callables, files, a PD controller) in simulate and cosimulate.

Independent checks:

* replaying a Hermite–Simpson lift prediction's torques forward with the
  monolithic reference reproduces its motion to the transcription's own error:
  max |θ − θ_pred| 5.7e-5 rad at 50 intervals, 3.4e-6 at 100 (and 2.3e-7 at
  200: 4th order, Hermite–Simpson's), because the torques are interpolated as
  the transcription does (a parabola through node, midpoint, node); from a
  start 0.01 rad off, the predicted torques alone end 0.15 rad away, while a PD
  controller with them as feedforward is back within 7e-5 rad after 0.3 s;
* a fixed-step run converges to the reference at its own order (RK4: 16× per
  halving) with a time-varying input, since every stage sees it at its own time;
* the co-simulation keeps its order with a time-varying input (the body sees a
  quadratic through the input's start, middle and end of each macro step);
* the input work the run reports equals ``∫ τ·v dt`` recomputed from the saved
  columns.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import equipoise as eq
from equipoise.cli import app
from equipoise.coupling.master import CosimMaster
from equipoise.errors import InputError
from equipoise.prediction import HermiteSimpson
from equipoise.prediction.tasks import lift_problem
from equipoise.results import Trajectory
from equipoise.system.inputs import check_tau
from equipoise.system.signals import InputSignal, PDController


def tau_wave(t):
    return [2.0 * np.sin(3 * t), np.cos(2 * t)]


@pytest.fixture(scope="module")
def case():
    return eq.get_case("two-link-smd", "horizontal")


@pytest.fixture(scope="module")
def lift():
    problem = lift_problem()
    return problem, {N: eq.predict(problem, transcription=HermiteSimpson(N)) for N in (50, 100)}


def _x0(system, P):
    names = system.coordinate_names
    return np.r_[[P[c][0] for c in names], [P[c + "_dot"][0] for c in names]]


def _max_theta_error(P, run):
    return max(float(np.max(np.abs(P[c] - run[c]))) for c in ("theta1", "theta2"))


def test_replaying_a_predicted_lift_reproduces_it_to_the_transcription_error(lift):
    problem, results = lift
    err = {}
    for N, res in results.items():
        P = res.trajectory
        run = eq.simulate(problem.system, _x0(problem.system, P), t_end=problem.horizon, dt=P.time[1] - P.time[0],
                          tau=P)
        assert run.meta["input"]["interpolation"] == "quadratic"  # Hermite–Simpson's own
        assert np.allclose(run["tau_theta1"], P["tau_theta1"], rtol=0, atol=1e-9)
        err[N] = _max_theta_error(P, run)
    # measured 5.7e-5 and 3.4e-6 rad: fourth order, as the transcription
    assert err[50] < 1e-4 and err[100] < 1e-5 and err[50] / err[100] > 8, err


def test_pd_control_tracks_the_predicted_lift_where_open_loop_drifts(lift):
    problem, results = lift
    P = results[50].trajectory
    x0, dt = _x0(problem.system, P), P.time[1] - P.time[0]
    pd = PDController(reference=P, kp=[2500.0, 2500.0], kd={"theta1": 100.0, "theta2": 100.0}, feedforward=P)
    nominal = eq.simulate(problem.system, x0, t_end=problem.horizon, dt=dt, tau=pd)
    assert _max_theta_error(P, nominal) < 3e-5  # measured 2.1e-5: the reference's spline between samples
    rec = nominal.meta["input"]
    assert rec["kind"] == "pd" and rec["kp"] == {"theta1": 2500.0, "theta2": 2500.0} and rec["kd"]["theta2"] == 100.0
    assert rec["feedforward"]["interpolation"] == "quadratic"
    # start 0.01 rad off: the predicted torques alone end 0.15 rad away (θ2); the controller is
    # back within 7e-5 rad after 0.3 s
    x0[0] += 0.01
    open_loop = eq.simulate(problem.system, x0, t_end=problem.horizon, dt=dt, tau=P)
    closed = eq.simulate(problem.system, x0, t_end=problem.horizon, dt=dt, tau=pd)
    assert abs(open_loop["theta2"][-1] - P["theta2"][-1]) > 0.1
    late = P.time >= 0.3
    assert max(float(np.max(np.abs(P[c] - closed[c])[late])) for c in ("theta1", "theta2")) < 1e-4
    # the columns report the torque applied, feedforward plus feedback
    fb = 2500.0 * (P["theta1"] - closed["theta1"]) + 100.0 * (P["theta1_dot"] - closed["theta1_dot"])
    assert np.allclose(closed["tau_theta1"], P["tau_theta1"] + fb, atol=1e-8)


def test_fixed_step_keeps_its_order_with_a_time_varying_input(case):
    ref = eq.simulate(case.system, case.x0, t_end=0.5, dt=1e-3, tau=tau_wave)
    assert ref.meta["input"]["kind"] == "callable" and ref.meta["input"]["spacing_s"] == pytest.approx(5e-4)
    err = [abs(eq.simulate(case.system, case.x0, t_end=0.5, dt=h, method="rk4", tau=tau_wave)["theta1"][-1]
               - ref["theta1"][-1]) for h in (4e-3, 2e-3)]
    assert 12 < err[0] / err[1] < 20, err  # measured 16.6


def test_a_constant_given_as_a_signal_matches_the_constant(case):
    const = eq.simulate(case.system, case.x0, t_end=0.3, dt=1e-3, tau=[1.0, 0.5])
    for method in ("reference", "rk4"):
        sig = eq.simulate(case.system, case.x0, t_end=0.3, dt=1e-3, method=method,
                          tau=InputSignal([0.0, 0.3], [[1.0, 1.0], [0.5, 0.5]], interpolation="linear"))
        ref = const if method == "reference" else eq.simulate(case.system, case.x0, t_end=0.3, dt=1e-3, method="rk4",
                                                              tau=[1.0, 0.5])
        assert np.max(np.abs(sig["theta1"] - ref["theta1"])) < 1e-11


def test_input_work_matches_the_torques_on_the_saved_columns(case):
    run = eq.simulate(case.system, case.x0, t_end=0.5, dt=5e-4, tau=tau_wave)
    p = run["tau_theta1"] * run["theta1_dot"] + run["tau_theta2"] * run["theta2_dot"]
    h = run.time[1] - run.time[0]
    simpson = h / 3 * (p[0] + 4 * p[1:-1:2].sum() + 2 * p[2:-1:2].sum() + p[-1])
    assert run.meta["energy"]["input_work_J"] == pytest.approx(simpson, rel=1e-8)
    assert run.meta["energy"]["max_rel_balance_error"] < 1e-9


def test_cosimulation_keeps_its_order_with_a_time_varying_input(case):
    ref = eq.simulate(case.system, case.x0, t_end=0.5, dt=1e-3, tau=tau_wave)
    err = []
    for H in (2e-3, 1e-3):
        res = eq.cosimulate(case.system, case.x0, t_end=0.5, dt=H, scheme="implicit", tau=tau_wave)
        err.append(abs(res.trajectory["theta1"][-1] - ref["theta1"][-1]))
        assert "tau_theta1" in res.trajectory and res.trajectory.meta["input"]["kind"] == "callable"
    assert err[1] < 1e-9 and err[0] / err[1] > 12, err  # measured 5.9e-10 -> 2.9e-11 (ratio 20)
    master = CosimMaster(case.system, "implicit", dt=1e-3, tau=tau_wave, t_end=0.5)
    master.init(0.0, case.x0)
    for _ in range(500):
        x = master.step()
    assert x[0] == pytest.approx(res.trajectory["theta1"][-1], abs=1e-13)


def test_bad_time_varying_inputs_are_one_input_error(case, tmp_path):
    sysm, x0 = case.system, case.x0
    with pytest.raises(InputError, match=r"covers \[0, 0.1\] s; the run needs \[0, 0.2\] s"):
        eq.simulate(sysm, x0, t_end=0.2, dt=1e-3, tau=InputSignal([0.0, 0.1], [[0, 0], [0, 0]]))
    with pytest.raises(InputError, match="returned 1 numbers"):
        eq.simulate(sysm, x0, t_end=0.1, dt=1e-3, tau=lambda t: [t])
    bad = tmp_path / "torques.csv"
    Trajectory(np.linspace(0, 1, 5), {"tau_theta1": np.zeros(5)}).to_csv(bad)
    with pytest.raises(InputError, match=r"torques.csv: no torque column for 'theta2'"):
        eq.simulate(sysm, x0, t_end=0.1, dt=1e-3, tau=bad)
    with pytest.raises(InputError, match="not a controller"):
        eq.cosimulate(sysm, x0, t_end=0.01, dt=1e-3, tau=PDController(reference=bad, kp=1.0))
    with pytest.raises(InputError, match="constant tau"):
        check_tau(tau_wave, 2)
    with pytest.raises(InputError, match="kp names"):
        eq.simulate(sysm, x0, t_end=0.1, dt=1e-3,
                    tau=PDController(reference=eq.simulate(sysm, x0, t_end=0.1, dt=1e-3), kp={"elbow": 1.0}))


runner = CliRunner()


def test_cli_replays_a_prediction_folder_and_tracks_it(lift, tmp_path):
    problem, results = lift
    P = results[50].trajectory
    pred = tmp_path / "lift"
    pred.mkdir()
    P.to_csv(pred / "trajectory.csv")
    (pred / "summary.json").write_text(json.dumps({"transcription": "hermite-simpson"}))
    spec = tmp_path / "lift.yaml"  # never written
    # the lift's system, hanging at rest: the built-in case at its vertical position
    out = tmp_path / "replay"
    r = runner.invoke(app, ["simulate", "two-link-smd", "--case", "vertical", "--t-end", "0.9", "--dt", "0.009",
                            "--tau-from", str(pred), "--out", str(out), "--no-animation"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["input"]["kind"] == "file" and summary["input"]["file"].endswith("lift/trajectory.csv")
    assert summary["input"]["interpolation"] == "quadratic"
    run = Trajectory.from_csv(out / "trajectory.csv")
    assert np.allclose(run["tau_theta2"], P["tau_theta2"], atol=1e-9)
    out2 = tmp_path / "tracked"
    r = runner.invoke(app, ["simulate", "two-link-smd", "--case", "vertical", "--t-end", "0.9", "--dt", "0.009",
                            "--tau-from", str(pred), "--track", str(pred), "--pd-kp", "2500", "--pd-kd", "100,100",
                            "--rtol", "1e-11", "--out", str(out2), "--no-animation"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out2 / "summary.json").read_text())
    assert summary["input"]["kind"] == "pd" and summary["input"]["kp"] == {"theta1": 2500.0, "theta2": 2500.0}
    assert summary["solver"]["rtol"] == 1e-11
    for args, msg in ((["--pd-kp", "10"], "--pd-kp and --pd-kd need --track"),
                      (["--track", str(pred)], "--track needs --pd-kp"),
                      (["--tau-from", str(spec)], "no such file"),
                      (["--method", "rk4", "--rtol", "1e-9"], "a fixed-step method has none")):
        r = runner.invoke(app, ["simulate", "two-link-smd", "--t-end", "0.1", "--out", str(tmp_path / "x"), *args])
        assert r.exit_code == 2 and msg in " ".join(r.output.split()), (args, r.output)
        assert r.exception is None or isinstance(r.exception, SystemExit), (args, r.exception)


def test_named_signal_rows_are_taken_by_name(case):
    by_name = eq.simulate(case.system, case.x0, t_end=0.1, dt=1e-3, tau=InputSignal(
        [0.0, 0.1], [[1.0, 1.0], [0.0, 0.0]], names=("theta2", "theta1"), interpolation="linear"))
    const = eq.simulate(case.system, case.x0, t_end=0.1, dt=1e-3, tau=[0.0, 1.0])
    assert np.max(np.abs(by_name["theta1"] - const["theta1"])) < 1e-12
