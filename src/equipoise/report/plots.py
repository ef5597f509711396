"""Figures from results (never from solvers): one function per figure kind.

Every function takes :class:`~equipoise.results.Trajectory` objects (or, for
convergence, the steps and errors that :mod:`.compare` computed), returns a
matplotlib ``Figure`` and never shows it; :func:`save_figure` writes PNGs
atomically.  Figures are made with matplotlib's object API
(:func:`new_figure`: a ``Figure`` on its own Agg canvas), never through
``pyplot``, so everything runs headless and importing this module leaves the
user's backend as it was.

Figure kinds:

* :func:`plot_overlay`: quantities against time for several runs, with the
  reference as a wide grey band;
* :func:`plot_error_time`: ``|run - reference|`` against time (semilog);
* :func:`plot_error_vs_step`: ``errors.csv`` rows as error against step on
  log-log axes, one panel per quantity, each method's fitted order in the
  legend, the reference's error floor drawn and the steps at it hollow (not
  fitted);
* :func:`plot_torques`: the ``tau_<joint>`` columns;
* :func:`plot_coordinates`, :func:`plot_wrenches`: one run's coordinates and
  equipment loads (overlays with fixed column choices).

Colours: a run's label picks its colour (:func:`color_for`), the same in
every figure — the built-in methods have fixed colours, other labels a
colour derived from a hash of the label; the reference is always black.
A legend is drawn only where there is more than one series to tell apart.
A signal that stays within round-off of a constant (:data:`ROUNDOFF_REL`) is
drawn flat and labelled as such, not autoscaled into noise.
"""

from __future__ import annotations

import io
import zlib
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from equipoise.results.atomic import atomic_write_bytes
from equipoise.results.compare import error_series, fit_loglog, fit_orders
from equipoise.results.trajectory import Trajectory

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
           "#bcbd22", "#7f7f7f")
# fixed colours: the methods that ship with equipoise, and the demo's initial positions
LABEL_COLORS = {
    "reference": "#000000", "cvodes": "#000000", "equipoise": "#1f77b4",
    "rk4": "#1f77b4", "rk3": "#2ca02c", "heun": "#ff7f0e", "euler": "#d62728",
    "vertical": "#9467bd", "intermediate": "#1f77b4", "horizontal": "#ff7f0e",
    # driven solvers and prediction transcriptions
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
# a signal whose spread is below this, relative to max(1, its magnitude), is round-off about a constant
ROUNDOFF_REL = 1e-12


def new_figure(**kwargs) -> Figure:
    """A ``Figure`` on its own Agg canvas (no pyplot, no backend switch, nothing to close)."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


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
    labels = {lab for ax in axes for lab in ax.get_legend_handles_labels()[1]}
    if len(labels) > 1:  # one series needs no legend
        axes[0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _axes(n: int, height: float = 2.2):
    if n < 1:
        raise ValueError("nothing to plot: no quantities given")
    fig = new_figure(figsize=(8, height * n + 0.7))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    return fig, list(axes[:, 0])


def roundoff_constant(values: Sequence[np.ndarray]) -> tuple[float, float] | None:
    """``(constant, max |Δ|)`` when every array stays within round-off of one constant, else ``None``."""
    ys = [np.asarray(v, float).ravel() for v in values if np.size(v)]
    if not ys:
        return None
    allv = np.concatenate(ys)
    if not np.all(np.isfinite(allv)):
        return None
    c = float(allv[0])
    spread = float(np.max(np.abs(allv - c)))
    if spread > ROUNDOFF_REL * max(1.0, float(np.max(np.abs(allv)))):
        return None
    return c, spread


def _flat_axis(ax, constant: float, spread: float) -> None:
    """Hold a round-off-constant axis at ``constant`` and say so, instead of autoscaling the noise."""
    d = max(0.05 * abs(constant), 0.05)
    ax.set_ylim(constant - d, constant + d)
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    ax.text(0.5, 0.62, f"constant within round-off (max |Δ| = {spread:.1e})", transform=ax.transAxes,
            ha="center", va="center", fontsize=8, color="0.3")


def plot_overlay(runs: Mapping[str, Trajectory], names: Sequence[str], *, reference: Trajectory | None = None,
                 title: str = "") -> Figure:
    """Overlay of ``names`` (one axis each) for several runs, with an optional reference."""
    if not runs:
        raise ValueError("plot_overlay needs at least one run")
    fig, axes = _axes(len(names))
    for ax, name in zip(axes, names):
        shown = []
        if reference is not None and name in reference:
            ax.plot(reference.time, reference[name], label="reference", **REFERENCE_STYLE)
            shown.append(reference[name])
        for label, tr in runs.items():
            if name in tr:
                ax.plot(tr.time, tr[name], color=color_for(label), lw=1.1, label=label)
                shown.append(tr[name])
        flat = roundoff_constant(shown)
        if flat is not None:
            _flat_axis(ax, *flat)
        ax.set_ylabel(axis_label(name, _unit(name, *runs.values(), reference)))
        ax.grid(alpha=0.3)
    return _finish(fig, axes, title)


plot_columns = plot_overlay  # the former name, kept for existing callers


def plot_coordinates(traj: Trajectory, *, label: str = "equipoise", reference: Trajectory | None = None) -> Figure:
    """Every coordinate and its rate against time."""
    coords = traj.meta.get("coordinates") or [n for n in traj.names if n + "_dot" in traj.columns]
    names = [c for c in coords] + [c + "_dot" for c in coords]
    return plot_overlay({label: traj}, names, reference=reference, title="coordinates")


def plot_wrenches(traj: Trajectory, *, label: str = "equipoise", reference: Trajectory | None = None) -> Figure:
    """The equipment's reaction wrench on the body (force components that are not identically zero)."""
    names = [n for n in traj.names if n.rsplit(".", 1)[-1] in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    if not names:
        raise ValueError("no equipment wrench columns (<equipment>.Fx ...) to plot")
    names = [n for n in names if float(abs(traj[n]).max()) > 1e-12] or names[:1]
    return plot_overlay({label: traj}, names, reference=reference, title="equipment reaction on the body")


def torque_columns(traj: Trajectory) -> list[str]:
    return [n for n in traj.names if n.startswith("tau_")]


def plot_torques(runs: Mapping[str, Trajectory], *, reference: Trajectory | None = None,
                 title: str = "joint torques") -> Figure:
    """The joint torques (``tau_<joint>`` columns, N·m or N) of several runs."""
    names = []
    for tr in runs.values():
        names += [n for n in torque_columns(tr) if n not in names]
    if not names:
        raise ValueError("no joint torque columns (tau_<joint>) in these runs")
    return plot_overlay(runs, names, reference=reference, title=title)


def plot_error_time(runs: Mapping[str, Trajectory], reference: Trajectory, names: Sequence[str], *,
                    title: str = "error against the reference") -> Figure:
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


def plot_error_vs_step(rows: Sequence[Mapping], quantities: Sequence[str] | None = None, *,
                       orders: Sequence[Mapping] | None = None, step_label: str = "step h [s]",
                       error_label: str = "max |error|", title: str = "") -> Figure:
    """``errors.csv`` rows as max error against step, log-log, one panel per quantity.

    Each method's points, its least-squares line and its order
    (:func:`~equipoise.results.compare.fit_orders`; computed here, with no
    floor, when ``orders`` is not given) in the legend.  Where the orders
    carry the reference's error floor, it is drawn as a dashed line, and the
    steps at it are hollow markers that the fit leaves out.
    """
    rows = list(rows)
    if not rows:
        raise ValueError("plot_error_vs_step needs errors.csv rows")
    quantities = list(dict.fromkeys(r["quantity"] for r in rows)) if quantities is None else list(quantities)
    if not quantities:
        raise ValueError("nothing to plot: no quantities given")
    fitted = {(o["method"], o["quantity"]): o for o in (fit_orders(rows) if orders is None else orders)}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    ncol = min(3, len(quantities))
    nrow = -(-len(quantities) // ncol)
    fig = new_figure(figsize=(4.6 * ncol, 3.7 * nrow + 0.5))
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    any_floor = False
    for ax, q in zip(axes, quantities):
        unit, floor = "", None
        for m in methods:
            pts = sorted((float(r["dt"]), float(r["max_abs_error"])) for r in rows
                         if r["method"] == m and r["quantity"] == q and float(r["max_abs_error"]) > 0)
            unit = unit or next((r.get("unit") or "" for r in rows if r["quantity"] == q), "")
            if not pts:
                continue
            o = fitted.get((m, q), {})
            floor = o.get("error_floor", floor)
            excluded = set(o.get("steps_at_floor", ()))
            col = color_for(m)
            keep = [(h, e) for h, e in pts if h not in excluded]
            drop = [(h, e) for h, e in pts if h in excluded]
            p = o.get("fitted_order")
            label = f"{m}: order {p:.2f}" if p is not None else f"{m}: no order (fewer than two steps fitted)"
            if keep:
                ax.loglog([h for h, _ in keep], [e for _, e in keep], "o", color=col, label=label)
            if drop:
                any_floor = True
                ax.loglog([h for h, _ in drop], [e for _, e in drop], "o", mfc="none", color=col,
                          label=None if keep else label)
            if p is not None and len(keep) >= 2:
                hh = np.array([h for h, _ in keep])
                slope, c = fit_loglog(hh, [e for _, e in keep])
                ends = np.array([hh.min(), hh.max()])
                ax.loglog(ends, 10 ** c * ends ** slope, "-", color=col, lw=1.0, alpha=0.7)
        if floor:
            ax.axhline(floor, color="0.4", ls="--", lw=0.9, label="reference's error floor")
        ax.set_xlabel(step_label)
        ax.set_ylabel(axis_label(f"{error_label} of {q}", unit), fontsize=9)
        ax.set_title(q, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7, title="fitted least-squares slope", title_fontsize=7)
    for ax in axes[len(quantities):]:
        ax.set_visible(False)
    sub = title or "convergence"
    if any_floor:
        sub += "\nhollow: error at the reference's floor, left out of the fit"
    fig.suptitle(sub, fontsize=10)
    fig.tight_layout()
    return fig


def figure_png(fig: Figure, *, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_figure(fig: Figure, path: str | Path, *, dpi: int = 110) -> Path:
    """Write the figure as a PNG, atomically, and close it."""
    return atomic_write_bytes(path, figure_png(fig, dpi=dpi))
