"""The sweep report: each output over two parameters, parallel coordinates for more, the best variants, the failures.

Figures use matplotlib's object API (``Figure`` + the Agg canvas), so making a
report never changes the backend a user has chosen.
"""

from __future__ import annotations

import numpy as np

from equipoise.report.html import Image, KeyValues, Section, Table, Text, write_report

BEST_ROWS = 10


def _figure(w: float = 6.0, h: float = 4.2):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _surface(result, output: str, x: str, y: str, *, log: tuple[bool, bool] = (False, False)):
    """``output`` over parameters ``x`` and ``y``: a heat map on a full grid, else points coloured by value."""
    X, Y, Z = result.column(x), result.column(y), result.column(output)
    ok = np.isfinite(Z)
    fig = _figure()
    ax = fig.add_subplot()
    xs, ys = np.unique(X), np.unique(Y)
    if ok.sum() and xs.size * ys.size == X.size and xs.size > 1 and ys.size > 1:
        grid = np.full((ys.size, xs.size), np.nan)
        grid[np.searchsorted(ys, Y), np.searchsorted(xs, X)] = Z
        mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(grid), shading="nearest")
    else:
        mesh = ax.scatter(X[ok], Y[ok], c=Z[ok], s=24)
        if (~ok).any():
            ax.scatter(X[~ok], Y[~ok], marker="x", color="k", s=24, label="failed")
            ax.legend(loc="best")
    fig.colorbar(mesh, ax=ax, label=output)
    if log[0]:
        ax.set_xscale("log")
    if log[1]:
        ax.set_yscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{output} over {x} and {y}")
    fig.tight_layout()
    return fig


def _parallel(result, columns: list[str]):
    """Parallel coordinates: each variant a line across its normalised parameters and outputs."""
    data = np.column_stack([result.column(c) for c in columns])
    ok = np.all(np.isfinite(data), axis=1)
    fig = _figure(max(6.0, 1.3 * len(columns)), 4.2)
    ax = fig.add_subplot()
    lo, hi = np.nanmin(data, axis=0), np.nanmax(data, axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    norm = (data - lo) / span
    color_by = data[:, -1]
    cmin, cmax = np.nanmin(color_by[ok]) if ok.any() else 0.0, np.nanmax(color_by[ok]) if ok.any() else 1.0
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    for row, c in zip(norm[ok], color_by[ok]):
        ax.plot(range(len(columns)), row, color=cmap((c - cmin) / (cmax - cmin) if cmax > cmin else 0.5),
                alpha=0.5, lw=0.8)
    ax.set_xticks(range(len(columns)), [f"{c}\n[{l:.3g}, {h:.3g}]" for c, l, h in zip(columns, lo, hi)],
                  fontsize=8)
    ax.set_yticks([])
    ax.set_title(f"parallel coordinates (colour: {columns[-1]})")
    fig.tight_layout()
    return fig


def write_sweep_report(result, spec) -> None:
    """``report.html`` in the sweep's folder (see the module docstring)."""
    names, outputs = result.names, list(spec.outputs)
    c = result.counts
    sections = [Section("What was run", [
        Text(f"{spec.mode} of {', '.join(f'{k} {v}' for k, v in spec.base.model_dump(exclude_none=True).items())} over {len(names)} parameter"
             f"{'s' if len(names) != 1 else ''} ({spec.sampling} sampling), on {result.executor}."),
        KeyValues({"status": result.status, "variants": c["variants"], "done": c["done"], "failed": c["failed"],
                   "skipped (done before)": c["skipped"], "missing": c["missing"],
                   "wall time [s]": round(result.wall_time_s, 3), "options": dict(spec.options)},
                  "counts and settings"),
    ])]
    figures = []
    if len(names) >= 2:
        log = tuple(spec.parameters[n].scale == "log" for n in names[:2])
        figures += [Image(_surface(result, o, names[0], names[1], log=log), f"{o} over {names[0]} and {names[1]}"
                          + (f" (other parameters: {', '.join(names[2:])})" if len(names) > 2 else ""))
                    for o in outputs]
    if len(names) + len(outputs) >= 3:
        figures.append(Image(_parallel(result, names + outputs), "every variant across its parameters and "
                             "outputs, each axis scaled to its range"))
    if len(names) == 1:
        for o in outputs:
            fig = _figure()
            ax = fig.add_subplot()
            ax.plot(result.column(names[0]), result.column(o), "o-")
            ax.set_xlabel(names[0])
            ax.set_ylabel(o)
            fig.tight_layout()
            figures.append(Image(fig, f"{o} against {names[0]}"))
    if figures:
        sections.append(Section("Figures", figures))
    good = [r for r in result.rows if r["status"] != "failed" and np.isfinite(r["outputs"].get(outputs[0], np.nan))]
    good.sort(key=lambda r: r["outputs"][outputs[0]])
    sections.append(Section("Best variants", [Table(
        names + outputs, [[r["parameters"][n] for n in names] + [r["outputs"].get(o) for o in outputs]
                          for r in good[:BEST_ROWS]],
        f"the {min(BEST_ROWS, len(good))} variants with the smallest {outputs[0]}")]))
    if result.errors:
        sections.append(Section("Failures", [Table(
            names + ["error", "message"], [[e["parameters"][n] for n in names] + [e["error_type"], e["error"]]
                                           for e in result.errors[:50]],
            f"{len(result.errors)} variants failed (each is in summary.json with its error)")]))
    write_report(result.out, f"sweep: {spec.name}", sections)
