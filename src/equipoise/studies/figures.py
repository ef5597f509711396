"""Figures of the driven studies (from results only; never shown, Agg backend).

* :func:`plot_overlay`: the runs at one step against the reference, one axis
  per quantity (the manner of the thesis's Figures 3-7 to 3-12);
* :func:`plot_error_vs_step`: max error against step on log-log axes, one
  line per solver, labelled with its fitted order.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from equipoise.report.plots import PALETTE, plot_columns, plt
from equipoise.results.trajectory import Trajectory


def plot_overlay(runs: Mapping[str, Trajectory], quantities: Sequence[str], *, reference: Trajectory,
                 title: str = "") -> "plt.Figure":
    """Each run's ``quantities`` over time, with the reference underneath."""
    return plot_columns(runs, list(quantities), reference=reference, title=title)


def plot_error_vs_step(errors: Sequence[dict], orders: Sequence[dict], quantities: Sequence[str], *,
                       title: str = "") -> "plt.Figure":
    """Max absolute error against the step, per quantity and solver, with the fitted order in the legend."""
    ncol = min(3, len(quantities))
    nrow = math.ceil(len(quantities) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.3 * nrow), squeeze=False)
    solvers = list(dict.fromkeys(r["solver"] for r in errors))
    fitted = {(o["solver"], o["quantity"]): o["fitted_order"] for o in orders}
    for ax, q in zip(axes.ravel(), quantities):
        for k, s in enumerate(solvers):
            pts = sorted((r["dt"], r["max_abs_error"]) for r in errors if r["solver"] == s and r["quantity"] == q)
            pts = [p for p in pts if p[1] > 0]
            if not pts:
                continue
            p = fitted.get((s, q))
            lab = f"{s} (order {p:.2f})" if p is not None else s
            ax.loglog([x for x, _ in pts], [y for _, y in pts], "o-", color=PALETTE[k % len(PALETTE)], label=lab)
        ax.set_title(q, fontsize=9)
        ax.set_xlabel("step [s]")
        ax.set_ylabel("max |error|")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(quantities):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
