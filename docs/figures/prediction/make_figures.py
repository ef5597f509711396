"""The figures of docs/prediction.md (about a minute): ``PYTHONPATH=src python docs/figures/prediction/make_figures.py``."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from equipoise.cases import get_case  # noqa: E402
from equipoise.prediction import (BSpline, CouplingError, HermiteSimpson, Simultaneous, Staggered,  # noqa: E402
                               Trapezoidal, predict)
from equipoise.prediction.tasks import lift_problem, reference_free_fall, thesis_free_fall  # noqa: E402
from equipoise.report.plots import plot_overlay, save_figure  # noqa: E402

HERE = Path(__file__).parent


def free_fall():
    problem, _ = thesis_free_fall("horizontal")
    case = get_case("two-link-smd", "horizontal")
    runs, errs = {}, {}
    for label, tr in (("hermite-simpson 180", HermiteSimpson(180)), ("trapezoidal 180", Trapezoidal(180)),
                      ("bspline 48 / 180", BSpline(48, 180))):
        r = predict(problem, transcription=tr)
        ref = reference_free_fall(case.system, case.x0, dt=r.trajectory.time[1] - r.trajectory.time[0])
        runs[label] = r.trajectory
        errs[label] = (r.trajectory.time, np.abs(r.trajectory["theta1"] - ref["theta1"]),
                       np.abs(r.trajectory["smd.r"] - ref["smd.r"]))
    hs = {"prediction (hermite-simpson 180)": runs["hermite-simpson 180"]}
    save_figure(plot_overlay(hs, ["theta1", "theta2", "smd.r", "smd.r_dot", "smd.Fx", "smd.Fy"], reference=ref,
                             title="free fall from horizontal: prediction vs monolithic reference"),
                HERE / "free_fall_horizontal.png", dpi=80)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for label, (t, e_th, e_r) in errs.items():
        axes[0].semilogy(t, np.maximum(e_th, 1e-16), label=label)
        axes[1].semilogy(t, np.maximum(e_r, 1e-16), label=label)
    axes[0].axhline(1e-5, color="k", ls=":", label="threshold")
    axes[1].axhline(1e-6, color="k", ls=":")
    axes[0].set_ylabel("|θ1 − θ1,ref| [rad]")
    axes[1].set_ylabel("|r − r_ref| [m]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("free fall from horizontal: error of each transcription (simultaneous)")
    fig.tight_layout()
    save_figure(fig, HERE / "free_fall_errors.png", dpi=80)


def lift():
    problem = lift_problem()
    best = predict(problem, transcription=HermiteSimpson(100), starts=4, perturbation=1.0)
    other = predict(problem, transcription=HermiteSimpson(100))
    stag = predict(problem, transcription=HermiteSimpson(100), guess=best.trajectory,
                   coupling=Staggered(exchange="state", relaxation="aitken"))
    runs = {f"simultaneous, best (J = {best.objective:.1f})": best.trajectory,
            f"simultaneous, other minimum (J = {other.objective:.1f})": other.trajectory,
            f"staggered state/aitken (J = {stag.objective:.1f})": stag.trajectory}
    save_figure(plot_overlay(runs, ["theta1", "theta2", "tau_theta1", "tau_theta2", "smd.r"],
                             title="lift from hanging to horizontal in 0.9 s, minimum effort"),
                HERE / "lift.png", dpi=80)


def residuals():
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    problem, _ = thesis_free_fall("intermediate")
    cases = [(axes[0], problem, HermiteSimpson(90), "free fall from θ1 = −π/4", None)]
    lp = lift_problem()
    best = predict(lp, transcription=HermiteSimpson(100), starts=4, perturbation=1.0)
    cases.append((axes[1], lp, HermiteSimpson(100), "lift, 0.2 kg, k = 1000 N/m", best.trajectory))
    for ax, pr, tr, title, guess in cases:
        for ex in ("wrench", "state"):
            for rel in ("none", "fixed", "aitken"):
                try:
                    h = predict(pr, transcription=tr, guess=guess,
                                coupling=Staggered(exchange=ex, relaxation=rel)).residual_history
                except CouplingError as exc:
                    h = exc.residuals
                ax.semilogy(np.arange(1, len(h) + 1), h, "-" if ex == "state" else "--", label=f"{ex}/{rel}")
        ax.set_title(title)
        ax.set_xlabel("staggered iteration")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("max |Z̃ − Z| (N or m, m/s)")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, HERE / "staggered_residuals.png", dpi=80)


if __name__ == "__main__":
    free_fall()
    lift()
    residuals()
