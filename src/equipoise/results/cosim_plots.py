"""Figures of co-simulation stability studies (never drawn by the solvers).

Convergence, overlays (the thesis's Figures 5-2, 5-4, 5-6) and errors in
time use :mod:`equipoise.results.plots`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .plots import color_for, plt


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
            ax.loglog(x, np.where(h > 0, h, np.nan), "o-", color=color_for(lab), label=lab)
            ax.plot(x[h <= 0], np.full((h <= 0).sum(), ax.get_ylim()[0] if h.any() else 1e-5), "x",
                    color=color_for(lab))
        ax.set_title(f"k = {k:g} N/m")
        ax.set_xlabel("equipment mass / link mass")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("largest stable macro step [s]")
    axes[0, -1].legend(fontsize=7)
    fig.suptitle(title or "stability limits (x: unstable at every step tried)")
    fig.tight_layout()
    return fig
