"""Figures from results (never from solvers): one function per figure kind.

Every function takes :class:`~equipoise.results.Trajectory` objects, returns a
matplotlib ``Figure`` and never shows it; :func:`save_figure` writes PNGs
atomically.  The Agg backend is used, so everything runs headless.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .atomic import atomic_write_bytes  # noqa: E402
from .trajectory import Trajectory  # noqa: E402

# one colour per method/run label, stable across figures
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
REFERENCE_STYLE = {"color": "black", "lw": 2.2, "alpha": 0.35}


def _label(name: str, traj: Trajectory) -> str:
    u = traj.units.get(name, "")
    return f"{name} [{u}]" if u else name


def plot_columns(runs: Mapping[str, Trajectory], names: Sequence[str], *, reference: Trajectory | None = None,
                 title: str = "") -> "plt.Figure":
    """Overlay of ``names`` (one axis each) for several runs, with an optional reference."""
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        if reference is not None and name in reference:
            ax.plot(reference.time, reference[name], label="reference", **REFERENCE_STYLE)
        for k, (label, tr) in enumerate(runs.items()):
            if name in tr:
                ax.plot(tr.time, tr[name], color=PALETTE[k % len(PALETTE)], lw=1.1, label=label)
        any_tr = next(iter(runs.values()))
        ax.set_ylabel(_label(name, any_tr))
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_coordinates(traj: Trajectory, *, label: str = "equipoise", reference: Trajectory | None = None) -> "plt.Figure":
    """Every coordinate and its rate against time."""
    coords = traj.meta.get("coordinates") or [n for n in traj.names if n + "_dot" in traj.columns]
    names = [c for c in coords] + [c + "_dot" for c in coords]
    return plot_columns({label: traj}, names, reference=reference, title="coordinates")


def plot_wrenches(traj: Trajectory, *, label: str = "equipoise", reference: Trajectory | None = None) -> "plt.Figure":
    """The equipment's reaction wrench on the body (force components that are not identically zero)."""
    names = [n for n in traj.names if n.rsplit(".", 1)[-1] in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
    names = [n for n in names if float(abs(traj[n]).max()) > 1e-12] or names[:1]
    return plot_columns({label: traj}, names, reference=reference, title="equipment reaction on the body")


def save_figure(fig: "plt.Figure", path: str | Path, *, dpi: int = 110) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())
