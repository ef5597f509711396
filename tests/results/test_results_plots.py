"""Every plot function runs headless on every built-in case, with labelled axes, units and legends."""

from __future__ import annotations

import io

import casadi as ca
import matplotlib
import numpy as np
import pytest
from PIL import Image

from equipoise.cases import CASES
from equipoise.dynamics.functions import model_functions
from equipoise.results import Trajectory
from equipoise.results.compare import compare, fit_order, fit_orders, order_series
from equipoise.report.plots import (color_for, figure_png, plot_coordinates, plot_error_time, plot_error_vs_step,
                                     plot_overlay, plot_torques, plot_wrenches, save_figure)

from results_runs import short_run

STEPS = (0.02, 0.01, 0.005)


def with_torques(case, traj: Trajectory) -> Trajectory:
    """``tau_<joint>``: the primary's inverse dynamics along the run (the joint torques the load demands)."""
    prim = case.system.primary
    q = np.vstack([traj[c] for c in prim.coordinate_names])
    v = np.vstack([traj[c + "_dot"] for c in prim.coordinate_names])
    a = np.vstack([traj[c + "_ddot"] for c in prim.coordinate_names])
    tau = np.asarray(model_functions(prim)["id"].map(len(traj))(q, v, a), float).reshape(prim.nq, -1)
    cols = {**traj.columns, **{f"tau_{c}": tau[i] for i, c in enumerate(prim.coordinate_names)}}
    units = {**traj.units, **{f"tau_{c}": "N·m" for c in prim.coordinate_names}}
    return Trajectory(traj.time, cols, units, traj.meta)


def check_axes(fig, *, legend=True):
    axes = fig.get_axes()
    assert axes
    for ax in axes:
        assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), ax.get_ylabel()  # a unit on every y axis
    assert any(ax.get_xlabel() for ax in axes)
    if legend:
        assert any(ax.get_legend() is not None for ax in axes)
    png = figure_png(fig)
    assert Image.open(io.BytesIO(png)).size[0] > 300


@pytest.mark.parametrize("name", list(CASES))
def test_every_plot_on_every_builtin_case(name, tmp_path):
    case, ref = short_run(name)
    runs = {m: short_run(name, method=m, dt=0.01)[1] for m in ("rk4", "euler")}
    coords = list(ref.meta["coordinates"])
    check_axes(plot_overlay(runs, coords, reference=ref, title=name))
    check_axes(plot_coordinates(ref, reference=runs["rk4"]))
    if ref.meta["equipment"]:
        check_axes(plot_wrenches(ref), legend=False)  # one series: no legend
    else:
        with pytest.raises(ValueError, match="wrench"):
            plot_wrenches(ref)
    check_axes(plot_error_time(runs, ref, coords))
    rows = [row for m in ("rk4", "euler") for h in STEPS
            for row in compare(short_run(name, method=m, dt=h)[1], ref, [coords[0]]).rows(method=m, dt=h)]
    fig = plot_error_vs_step(rows)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    # the legend states each method's least-squares order (the integrators' orders are tested elsewhere)
    series = order_series(rows, quantity=coords[0])
    assert legend == [f"{m}: order {fit_order(*series[m]):.2f}" for m in ("rk4", "euler")]
    assert fig.axes[0].get_xscale() == "log" and fig.axes[0].get_yscale() == "log"
    check_axes(fig)
    fig = plot_torques({"reference": with_torques(case, ref), "rk4": with_torques(case, runs["rk4"])})
    assert [ax.get_ylabel() for ax in fig.axes] == [f"tau_{c} [N·m]" for c in case.system.primary.coordinate_names]
    check_axes(fig)
    assert save_figure(plot_coordinates(ref), tmp_path / "c.png").stat().st_size > 1000


def test_torques_need_torque_columns():
    with pytest.raises(ValueError, match="tau_"):
        plot_torques({"rk4": short_run("one-link")[1]})


def test_inverse_dynamics_torques_balance_the_equipment_load():
    # the data behind the torque figure, checked: with no actuation, the primary's inverse dynamics
    # equals the equipment's wrench mapped through the site Jacobian, tau = J^T [M; F] (to 1e-9 N·m,
    # the reference's integration and output accuracy)
    case, ref = short_run("two-link-smd")
    tr = with_torques(case, ref)
    J = model_functions(case.system.primary)["jac_tip2"]
    for k in (0, 100, 400):
        q = ca.DM([tr["theta1"][k], tr["theta2"][k]])
        w = np.array([tr[f"smd.{c}"][k] for c in ("Mx", "My", "Mz", "Fx", "Fy", "Fz")])
        expected = np.asarray(J(q), float).T @ w
        got = np.array([tr["tau_theta1"][k], tr["tau_theta2"][k]])
        np.testing.assert_allclose(got, expected, atol=1e-9)


def test_colours_follow_labels_across_figures():
    ref = short_run("one-link")[1]
    runs = {"heun": short_run("one-link", method="heun", dt=0.01)[1],
            "my scheme": short_run("one-link", method="rk3", dt=0.01)[1]}
    f1 = plot_overlay(runs, ["theta1"], reference=ref)
    f2 = plot_error_time({"my scheme": runs["my scheme"]}, ref, ["theta1"])
    c1 = {ln.get_label(): matplotlib.colors.to_hex(ln.get_color()) for ln in f1.axes[0].get_lines()}
    c2 = {ln.get_label(): matplotlib.colors.to_hex(ln.get_color()) for ln in f2.axes[0].get_lines()}
    assert c1["my scheme"] == c2["my scheme"] == color_for("my scheme")
    assert c1["heun"] == color_for("heun") != c1["my scheme"]
    assert c1["reference"] == "#000000"


def test_error_vs_step_draws_the_floor_and_leaves_its_steps_out():
    rows = [{"case": "", "method": "rk4", "dt": h, "quantity": "theta1", "unit": "rad", "max_abs_error": e}
            for h, e in ((0.01, 2e-6), (0.001, 2e-10), (0.0001, 1.5e-12))]
    fig = plot_error_vs_step(rows, orders=fit_orders(rows, floors={"theta1": 1e-11}))
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["rk4: order 4.00", "reference's error floor"]
    assert "left out of the fit" in fig._suptitle.get_text()
    hollow = [ln for ln in ax.get_lines() if ln.get_markerfacecolor() == "none"]
    assert len(hollow) == 1 and list(hollow[0].get_xdata()) == [0.0001]


def test_single_series_has_no_legend_and_roundoff_is_called_constant():
    t = np.linspace(0.0, 1.0, 50)
    noise = 3e-16 * np.sin(40 * t)  # the vertical case's θ2: round-off about 0
    tr = Trajectory(t, {"theta1": np.cos(t), "theta2": noise}, {"theta1": "rad", "theta2": "rad"})
    fig = plot_overlay({"equipoise": tr}, ["theta1", "theta2"])
    assert all(ax.get_legend() is None for ax in fig.axes)
    notes = [x.get_text() for x in fig.axes[1].texts]
    assert notes == ["constant within round-off (max |Δ| = 3.0e-16)"]
    lo, hi = fig.axes[1].get_ylim()
    assert hi - lo > 1e-3  # not autoscaled to the noise
    assert not fig.axes[0].texts  # a moving signal is drawn as it is
    two = plot_overlay({"a": tr, "b": tr}, ["theta1"])
    assert two.axes[0].get_legend() is not None


def test_importing_plots_and_animation_leaves_the_users_backend():
    """A user who chose a backend keeps it after importing equipoise's figure modules (a fresh interpreter)."""
    import subprocess
    import sys

    code = ("import matplotlib; matplotlib.use('svg'); before = matplotlib.get_backend(); "
            "import equipoise.report.plots, equipoise.report.animation, equipoise.report.cosim_plots; "
            "import equipoise.studies.driven, equipoise.cli.app; "
            "from equipoise.report.plots import plot_overlay, figure_png; from equipoise.results import Trajectory; "
            "import numpy as np; t = np.linspace(0, 1, 5); "
            "figure_png(plot_overlay({'a': Trajectory(t, {'x': t})}, ['x'])); "
            "print(before, matplotlib.get_backend())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["svg", "svg"]
