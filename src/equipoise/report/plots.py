"""Figures from results (never from solvers): one function per figure kind.

Every function takes :class:`~equipoise.results.Trajectory` objects (or, for
convergence, the steps and errors that :mod:`.compare` computed), returns a
matplotlib ``Figure`` and never shows it; :func:`save_figure` writes PNGs
atomically.  The Agg backend is used, so everything runs headless.

Figure kinds:

* :func:`plot_overlay`: quantities against time for several runs, with the
  reference as a wide grey band;
* :func:`plot_error_time`: ``|run - reference|`` against time (semilog);
* :func:`plot_error_vs_step`: error against step on log-log axes, with the
  fitted order of each method in the legend;
* :func:`plot_torques`: the ``tau_<joint>`` columns;
* :func:`plot_coordinates`, :func:`plot_wrenches`: one run's coordinates and
  equipment loads (overlays with fixed column choices).

Colours: a run's label picks its colour (:func:`color_for`), the same in
every figure — the built-in methods have fixed colours, other labels a
colour derived from a hash of the label; the reference is always black.
"""

from __future__ import annotations

import io
import zlib
from pathlib import Path
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from equipoise.results.atomic import atomic_write_bytes  # noqa: E402
from equipoise.results.compare import error_series, fit_loglog  # noqa: E402
from equipoise.results.trajectory import Trajectory  # noqa: E402

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
           "#bcbd22", "#7f7f7f")
# fixed colours: the methods that ship with equipoise, and the demo's initial positions
LABEL_COLORS = {
    "reference": "#000000", "cvodes": "#000000", "equipoise": "#1f77b4",
    "rk4": "#1f77b4", "rk3": "#2ca02c", "heun": "#ff7f0e", "euler": "#d62728",
    "vertical": "#9467bd", "intermediate": "#1f77b4", "horizontal": "#ff7f0e",
    # driven solvers (issue 3) and prediction transcriptions (issue 5)
    "frozen": "#d62728", "integrated": "#2ca02c",
    "hermite-simpson": "#1f77b4", "trapezoidal": "#ff7f0e", "bspline": "#9467bd",
    "simultaneous": "#1f77b4", "staggered": "#d62728",
    # co-simulation schemes: one distinct colour each (tab20), so no two share one in a figure
    "zoh-jacobi": "#d62728", "zoh-gauss-seidel": "#ff9896",
    "extrapolate1": "#8c564b", "extrapolate2": "#c49c94", "extrapolate3": "#e377c2",
    "iterate1-aitken": "#f7b6d2", "iterate2-aitken": "#bcbd22", "iterate3-aitken": "#dbdb8d",
    "implicit1-c0": "#aec7e8", "implicit1-c1": "#17becf", "implicit2-c0": "#9edae5",
    "implicit2-c1": "#2ca02c", "implicit3-c0": "#98df8a", "implicit3-c1": "#1f77b4",
}
REFERENCE_STYLE = {"color": "black", "lw": 2.6, "alpha": 0.3}


def color_for(label: str) -> str:
    """The colour of a run labelled ``label``: fixed for known methods, else from a hash of the label."""
    if label in LABEL_COLORS:
        return LABEL_COLORS[label]
    return PALETTE[zlib.crc32(label.encode("utf-8")) % len(PALETTE)]


def axis_label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def _unit(name: str, *trajs: Trajectory | None) -> str:
    for tr in trajs:
        if tr is not None and tr.units.get(name):
            return tr.units[name]
    return ""


def _finish(fig, axes, title: str, xlabel: str = "time [s]"):
    axes[-1].set_xlabel(xlabel)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _axes(n: int, height: float = 2.2):
    if n < 1:
        raise ValueError("nothing to plot: no quantities given")
    fig, axes = plt.subplots(n, 1, figsize=(8, height * n + 0.7), sharex=True, squeeze=False)
    return fig, list(axes[:, 0])


def plot_overlay(runs: Mapping[str, Trajectory], names: Sequence[str], *, reference: Trajectory | None = None,
                 title: str = "") -> "plt.Figure":
    """Overlay of ``names`` (one axis each) for several runs, with an optional reference."""
    if not runs:
        raise ValueError("plot_overlay needs at least one run")
    fig, axes = _axes(len(names))
    for ax, name in zip(axes, names):
        if reference is not None and name in reference:
            ax.plot(reference.time, reference[name], label="reference", **REFERENCE_STYLE)
        for label, tr in runs.items():
            if name in tr:
                ax.plot(tr.time, tr[name], color=color_for(label), lw=1.1, label=label)
        ax.set_ylabel(axis_label(name, _unit(name, *runs.values(), reference)))
        ax.grid(alpha=0.3)
    return _finish(fig, axes, title)


plot_columns = plot_overlay  # the former name, kept for existing callers


def plot_coordinates(traj: Trajectory, *, label: str = "equipoise", reference: Trajectory | None = None) -> "plt.Figure":
    """Every coordinate and its rate against time."""
    coords = traj.meta.get("coordinates") or [n for n in traj.names if n + "_dot" in traj.columns]
    names = [c for c in coords] + [c + "_dot" for c in coords]
    return plot_overlay({label: traj}, names, reference=reference, title="coordinates")


def plot_wrenches(traj: Trajectory, *, label: str = "equipoise", reference: Trajectory | None = None) -> "plt.Figure":
    """The equipment's reaction wrench on the body (force components that are not identically zero)."""
    names = [n for n in traj.names if n.rsplit(".", 1)[-1] in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    if not names:
        raise ValueError("no equipment wrench columns (<equipment>.Fx ...) to plot")
    names = [n for n in names if float(abs(traj[n]).max()) > 1e-12] or names[:1]
    return plot_overlay({label: traj}, names, reference=reference, title="equipment reaction on the body")


def torque_columns(traj: Trajectory) -> list[str]:
    return [n for n in traj.names if n.startswith("tau_")]


def plot_torques(runs: Mapping[str, Trajectory], *, reference: Trajectory | None = None,
                 title: str = "joint torques") -> "plt.Figure":
    """The joint torques (``tau_<joint>`` columns, N·m or N) of several runs."""
    names = []
    for tr in runs.values():
        names += [n for n in torque_columns(tr) if n not in names]
    if not names:
        raise ValueError("no joint torque columns (tau_<joint>) in these runs")
    return plot_overlay(runs, names, reference=reference, title=title)


def plot_error_time(runs: Mapping[str, Trajectory], reference: Trajectory, names: Sequence[str], *,
                    title: str = "error against the reference") -> "plt.Figure":
    """``|run - reference|`` of ``names`` against time, log scale (exact zeros are left as gaps)."""
    if not runs:
        raise ValueError("plot_error_time needs at least one run")
    fig, axes = _axes(len(names))
    for ax, name in zip(axes, names):
        drawn = False
        for label, tr in runs.items():
            if name not in tr:
                continue
            e = np.abs(error_series(tr, reference, name))
            ax.semilogy(tr.time, np.where(e > 0, e, np.nan), color=color_for(label), lw=1.0, label=label)
            drawn = drawn or bool(np.any(e > 0))
        if not drawn:
            ax.text(0.5, 0.5, "no error: identical to the reference", transform=ax.transAxes, ha="center")
        ax.set_ylabel(axis_label(f"|error {name}|", _unit(name, reference, *runs.values())))
        ax.grid(alpha=0.3, which="both")
    return _finish(fig, axes, title)


def plot_error_vs_step(series: Mapping[str, tuple[Sequence[float], Sequence[float]]], *, quantity: str,
                       unit: str = "", step_label: str = "step h [s]", error_label: str = "max |error|",
                       title: str = "") -> "plt.Figure":
    """Error against step on log-log axes; each method's fitted order (:func:`~.compare.fit_order`) in its legend.

    ``series`` maps a method label to ``(steps, errors)``, e.g. from
    :func:`~.compare.order_series` over ``errors.csv`` rows.
    """
    if not series:
        raise ValueError("plot_error_vs_step needs at least one series")
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for label, (h, e) in series.items():
        h, e = np.asarray(h, float), np.asarray(e, float)
        p, c = fit_loglog(h, e)
        col = color_for(label)
        ax.loglog(h, e, "o", color=col, label=f"{label}: order {p:.2f}")
        hh = np.array([h.min(), h.max()])
        ax.loglog(hh, 10 ** c * hh ** p, "-", color=col, lw=1.0, alpha=0.7)
    ax.set_xlabel(step_label)
    ax.set_ylabel(axis_label(f"{error_label} of {quantity}", unit))
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=8, title="fitted least-squares slope", title_fontsize=8)
    ax.set_title(title or f"convergence of {quantity}")
    fig.tight_layout()
    return fig


def figure_png(fig: "plt.Figure", *, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (the figure is closed)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def save_figure(fig: "plt.Figure", path: str | Path, *, dpi: int = 110) -> Path:
    """Write the figure as a PNG, atomically, and close it."""
    return atomic_write_bytes(path, figure_png(fig, dpi=dpi))
