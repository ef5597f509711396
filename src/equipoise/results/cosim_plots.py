"""Figures of co-simulation studies (never drawn by the solvers): convergence, error in time, stability.

The comparisons with the reference in the manner of the thesis's Figures
5-2, 5-4 and 5-6 use :func:`equipoise.results.plots.plot_columns`.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .plots import PALETTE, plt
from .trajectory import Trajectory


def plot_convergence(errors: Mapping[str, tuple[np.ndarray, np.ndarray]], orders: Mapping[str, float], *,
                     quantity: str, unit: str = "", title: str = "") -> "plt.Figure":
    """Log-log max-abs error against macro step, one line per scheme, fitted order in the legend."""
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for k, (label, (dts, errs)) in enumerate(errors.items()):
        ok = np.isfinite(errs) & (errs > 0)
        if not ok.any():
            continue
        order = orders.get(label, float("nan"))
        tag = f"{label} (order {order:.2f})" if np.isfinite(order) else label
        ax.loglog(dts[ok], errs[ok], "o-", color=PALETTE[k % len(PALETTE)], label=tag)
    ax.set_xlabel("macro step H [s]")
    ax.set_ylabel(f"max |error| of {quantity}" + (f" [{unit}]" if unit else ""))
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title or f"convergence to the monolithic reference: {quantity}")
    fig.tight_layout()
    return fig


def plot_error_history(runs: Mapping[str, Trajectory], reference: Trajectory, names: Sequence[str], *,
                       title: str = "") -> "plt.Figure":
    """``|run − reference|`` against time on a log axis, one panel per quantity."""
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        for k, (label, tr) in enumerate(runs.items()):
            e = np.abs(tr[name] - reference[name])
            ax.semilogy(tr.time, np.maximum(e, 1e-17), color=PALETTE[k % len(PALETTE)], lw=1.0, label=label)
        u = reference.units.get(name, "")
        ax.set_ylabel(f"|Δ {name}|" + (f" [{u}]" if u else ""))
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title or "error against the monolithic reference")
    fig.tight_layout()
    return fig


def plot_stability(rows: Sequence[dict], *, title: str = "") -> "plt.Figure":
    """Largest stable macro step against the equipment/link mass ratio, one panel per stiffness."""
    ks = sorted({r["k"] for r in rows})
    labels = list(dict.fromkeys(r["scheme"] for r in rows))
    fig, axes = plt.subplots(1, len(ks), figsize=(3.6 * len(ks), 3.8), sharey=True, squeeze=False)
    for ax, k in zip(axes[0], ks):
        for j, lab in enumerate(labels):
            pts = sorted((r["mass_ratio"], r["H_max"]) for r in rows if r["k"] == k and r["scheme"] == lab)
            x = np.array([p[0] for p in pts])
            h = np.array([p[1] for p in pts])
            ax.loglog(x, np.where(h > 0, h, np.nan), "o-", color=PALETTE[j % len(PALETTE)], label=lab)
            ax.plot(x[h <= 0], np.full((h <= 0).sum(), ax.get_ylim()[0] if h.any() else 1e-5), "x",
                    color=PALETTE[j % len(PALETTE)])
        ax.set_title(f"k = {k:g} N/m")
        ax.set_xlabel("equipment mass / link mass")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("largest stable macro step [s]")
    axes[0, -1].legend(fontsize=7)
    fig.suptitle(title or "stability limits (x: unstable at every step tried)")
    fig.tight_layout()
    return fig
