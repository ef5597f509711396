"""Figures of co-simulation stability studies (never drawn by the solvers).

Convergence, overlays (the thesis's Figures 5-2, 5-4, 5-6) and errors in
time use :mod:`equipoise.report.plots`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from equipoise.report.plots import PALETTE, new_figure

MARKERS = ("o", "s", "^", "D", "v", "P", "*", "X")


def plot_stability(rows: Sequence[dict], *, h_min: float, title: str = "") -> "Figure":
    """Largest stable macro step against the equipment/link mass ratio, one panel per stiffness.

    Rows with ``H_max == 0`` (unstable even at ``h_min``) are drawn as crosses on ``h_min``.
    """
    ks = sorted({r["k"] for r in rows})
    labels = list(dict.fromkeys(r["scheme"] for r in rows))
    fig = new_figure(figsize=(3.9 * len(ks), 4.0))
    axes = fig.subplots(1, len(ks), sharey=True, squeeze=False)
    for ax, k in zip(axes[0], ks):
        for j, lab in enumerate(labels):
            pts = sorted((r["mass_ratio"], r["H_max"]) for r in rows if r["k"] == k and r["scheme"] == lab)
            x, h = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
            style = {"color": PALETTE[j % len(PALETTE)], "marker": MARKERS[j % len(MARKERS)]}
            ax.loglog(x, np.where(h > 0, h, np.nan), "-", label=lab, **style)
            ax.loglog(x[h <= 0], np.full(int((h <= 0).sum()), h_min), "x", ms=9, color=style["color"])
        ax.set_title(f"k = {k:g} N/m")
        ax.set_xlabel("equipment mass / link-2 mass")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("largest stable macro step [s]")
    if len(labels) > 1:
        axes[0, -1].legend(fontsize=7)
    fig.suptitle(title or "stability limits")
    fig.tight_layout()
    return fig


def plot_energy_residual(steps, *, title: str = "") -> "Figure":
    """The energy residual of each macro step (J, |δE|, log scale) and, when it adapts, the macro step against time.

    ``steps`` is a co-simulation's per-step record (``coupling.csv``): ``energy_residual`` and, from an
    energy-controlled run, ``macro_step`` and ``energy_residual_ratio`` (the residual over its tolerance).
    """
    t = np.asarray(steps.time, float)
    er = np.abs(np.asarray(steps["energy_residual"], float))
    adaptive = "macro_step" in steps
    fig = new_figure(figsize=(7.5, 5.6 if adaptive else 3.4))
    axes = fig.subplots(2 if adaptive else 1, 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    ax.semilogy(t[1:], np.where(er[1:] > 0, er[1:], np.nan), ".", ms=2.5, color=PALETTE[0], label="|δE| per step")
    ax.set_ylabel("energy residual [J]")
    ax.grid(alpha=0.3, which="both")
    if adaptive:
        ratio = np.asarray(steps["energy_residual_ratio"], float)
        ax2 = ax.twinx()
        ax2.semilogy(t[1:], np.where(ratio[1:] > 0, ratio[1:], np.nan), "-", lw=0.6, color=PALETTE[1],
                     label="|δE| / tolerance")
        ax2.axhline(1.0, color=PALETTE[1], ls="--", lw=0.8)
        ax2.set_ylabel("residual / tolerance")
        H = np.asarray(steps["macro_step"], float)
        axes[1].semilogy(t[1:], H[1:], "-", color=PALETTE[2])
        axes[1].set_ylabel("macro step [s]")
        axes[1].grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title or "energy residual of the couplings")
    fig.tight_layout()
    return fig
