"""An interactive 3D view of a run: rotate, zoom, a time slider and play, in one offline HTML file.

Built with plotly: the figure is made in Python (no JavaScript build step),
plotly's ``scatter3d`` traces draw lines and markers with WebGL, plotly's frames with a
slider and play/pause buttons step through time, and ``include_plotlyjs=True``
embeds plotly.js so the page works offline.  The point layout is the GIF's
(:func:`~equipoise.report.animation.mechanism_frames`): the body as segments
joint to joint, each spring-type item as a coil from its site to its mass
(rest length and displacement scale as the GIF, named in the title), other
items as a rod to a marker at their centre of mass, and the reference as a
translucent grey ghost.  :func:`overlay_figure` draws two runs (of two
systems, e.g. with and without equipment) in one view on one time slider, the
second in orange, the legend naming both.  plotly is imported only when a view is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from equipoise.report.animation import (_auto_exaggeration, _scene, coordinate_frames, mechanism_frames)
from equipoise.results.atomic import atomic_output
from equipoise.results.trajectory import Trajectory
from equipoise.system.assembly import System

VIEW3D = "view3d.html"
VIEW3D_ID = "view3d"  # the view's element in its page
_BODY, _GHOST, _MASS = "#1f77b4", "rgba(120,120,120,1)", "#c0392b"
_OTHER, _OTHER_RODS, _OTHER_MASS = "#e67e22", "#9c4a0a", "#8e44ad"  # the second of two compared runs


def _coil(p0: np.ndarray, p1: np.ndarray, coils: int = 7, width: float = 0.04) -> np.ndarray:
    """A 3D zig-zag from ``p0`` to ``p1`` (K × 3), across a direction perpendicular to the spring."""
    d = p1 - p0
    L = float(np.linalg.norm(d))
    if L < 1e-12:
        return np.stack([p0, p1])
    u = d / L
    e = np.eye(3)[int(np.argmin(np.abs(u)))]
    n = np.cross(u, e)
    n /= np.linalg.norm(n)
    s = np.linspace(0.0, 1.0, 2 * coils + 4)
    side = np.zeros_like(s)  # straight ends, alternating sides between
    side[2:-2] = np.where(np.arange(2 * coils) % 2 == 0, 1.0, -1.0)
    return p0 + np.outer(s, d) + np.outer(side * width * min(L, 0.3), n)


def _polyline(pieces: list[np.ndarray]) -> tuple[list, list, list]:
    """x, y, z lists of several polylines (each K × 3) joined with gaps."""
    xs, ys, zs = [], [], []
    for p in pieces:
        xs += [*p[:, 0].tolist(), None]
        ys += [*p[:, 1].tolist(), None]
        zs += [*p[:, 2].tolist(), None]
    return xs, ys, zs


def _xyz(x, y, z) -> dict:
    return dict(x=list(x), y=list(y), z=list(z))


@dataclass(frozen=True)
class _Style:
    """How one motion is drawn: the body's colour and opacity, and the legend's prefix."""

    colour: str
    opacity: float = 1.0
    tag: str = ""
    rods: str = "#404040"
    masses: str = _MASS
    width: int = 7


_RUN = _Style(_BODY)
_REFERENCE = _Style(_GHOST, 0.3, "reference ", _GHOST, _GHOST, 9)


def _frame_traces(scene, k: int, style: _Style) -> list[dict]:
    """The traces of frame ``k``: body segments, joints, springs, equipment rods and masses."""
    body = _polyline([seg[k] for seg in scene.rods])
    joints = scene.joints[k]
    springs = _polyline([_coil(a[k], m[k]) for _, a, m, _ in scene.springs]
                        + [np.stack([p0[k], p1[k]]) for p0, p1 in scene.lines])
    masses = [m[k] for _, _, m, _ in scene.springs] + [p[k] for p, _, _ in scene.blobs]
    kg = [mm for *_, mm in scene.springs] + [mm for _, mm, _ in scene.blobs]
    M = np.array(masses).reshape(-1, 3)
    group = dict(legendgroup=style.tag or "run")  # a click on the legend shows or hides the whole motion
    line = dict(type="scatter3d", mode="lines", opacity=style.opacity, hoverinfo="skip", **group)
    dots = dict(type="scatter3d", mode="markers", opacity=style.opacity, **group)
    return [
        {**line, **_xyz(*body), "name": f"{style.tag}body", "line": dict(color=style.colour, width=style.width)},
        {**dots, **_xyz(*joints.tolist()), "name": f"{style.tag}joints", "showlegend": False,
         "marker": dict(size=3, color="white", line=dict(color=style.colour, width=2))},
        {**line, **_xyz(*springs), "name": f"{style.tag}springs and rods", "line": dict(color=style.rods, width=3)},
        {**dots, **_xyz(*M.T.tolist()), "name": f"{style.tag}equipment masses", "text": [f"{m:g} kg" for m in kg],
         "marker": dict(size=[6 + 6 * m ** (1 / 3) for m in kg], color=style.masses)},
    ]


def _eye(up: np.ndarray) -> np.ndarray:
    """A camera position looking at the scene from the front, a little from above and from the side."""
    others = [i for i in np.argsort(np.abs(up)) if i != int(np.argmax(np.abs(up)))]
    e = 0.6 * up
    e[others[0]] += 0.8
    e[others[1]] += 1.5
    return e


def _times(t0: float, t1: float, fps: int, max_frames: int) -> np.ndarray:
    if not (fps >= 1 and max_frames >= 2):
        raise ValueError(f"need fps >= 1 and max_frames >= 2, got fps={fps}, max_frames={max_frames}")
    n = max(1, min(max_frames, int(math.floor((t1 - t0) * fps + 1e-9)) + 1))
    return np.linspace(t0, t1, n) if n > 1 else np.array([t0])


def _up(system: System) -> np.ndarray | None:
    g = np.asarray(system.model.gravity, float)
    return -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else None


def view3d_figure(system: System, traj: Trajectory, *, reference: Trajectory | None = None, fps: int = 25,
                  max_frames: int = 200, title: str | None = None):
    """The plotly Figure of :func:`view3d_html`: one frame per sampled time, a slider and play/pause."""
    times = _times(float(traj.time[0]), float(traj.time[-1]), fps, max_frames)
    motions = [(system, traj, times, _RUN)]
    if reference is not None:
        motions.append((system, reference, times, _REFERENCE))
    return _figure(motions, times, heading=title or traj.meta.get("model", "mechanism"))


def overlay_figure(system_a: System, traj_a: Trajectory, system_b: System, traj_b: Trajectory, *,
                   labels: Sequence[str] = ("A", "B"), fps: int = 25, max_frames: int = 200,
                   title: str | None = None):
    """Two motions in one 3D view on one time slider: A as :func:`view3d_figure` draws a run, B in orange.

    The two systems may differ (a body with and without its equipment).  The
    frames sample one time base from the earlier start to the later end; a
    motion shorter than that is drawn at its nearest end outside its own span
    (the title says so).  Two models whose gravity points different ways have
    no common "up" and are refused (:class:`~equipoise.errors.IncompatibleRunsError`), as are
    runs that lack their model's coordinates.
    """
    from equipoise.errors import IncompatibleRunsError

    la, lb = (str(x) for x in labels)
    if la == lb:
        la, lb = f"A {la}", f"B {lb}"
    ua, ub = _up(system_a), _up(system_b)
    if ua is not None and ub is not None and not np.allclose(ua, ub, atol=1e-9):
        raise IncompatibleRunsError(f"the runs cannot be drawn together: {la}'s gravity points along "
                                    f"{(-ua).tolist()}, {lb}'s along {(-ub).tolist()}")
    for lab, sys_, tr in ((la, system_a, traj_a), (lb, system_b, traj_b)):
        missing = [c for c in sys_.coordinate_names if c not in tr]
        if missing:
            raise IncompatibleRunsError(f"the runs cannot be drawn together: {lab} lacks its model's "
                                        f"coordinates {missing}")
    spans = [(float(tr.time[0]), float(tr.time[-1])) for tr in (traj_a, traj_b)]
    times = _times(min(s[0] for s in spans), max(s[1] for s in spans), fps, max_frames)
    held = [f"{lab} runs {s0:g}–{s1:g} s, drawn at its nearest end outside it"
            for lab, (s0, s1) in zip((la, lb), spans) if s0 > times[0] or s1 < times[-1]]
    motions = [(system_a, traj_a, np.clip(times, *spans[0]), _Style(_BODY, tag=f"{la}: ")),
               (system_b, traj_b, np.clip(times, *spans[1]), _Style(_OTHER, tag=f"{lb}: ", rods=_OTHER_RODS,
                                                                      masses=_OTHER_MASS))]
    return _figure(motions, times, heading=title or f"{lb} (orange) over {la} (blue)", notes=held)


def _figure(motions, times: np.ndarray, *, heading: str, notes: Sequence[str] = ()):
    """The figure of ``motions`` (``(system, traj, times to sample it at, style)`` each) on the slider ``times``."""
    import plotly.graph_objects as go

    n = len(times)
    t0, t1 = float(times[0]), float(times[-1])
    frames_pts = [mechanism_frames(sys_, coordinate_frames(tr, sys_, tk)) for sys_, tr, tk, _ in motions]
    allp = np.concatenate([p for p, _ in frames_pts], axis=2)
    lo, hi = allp.min(axis=(0, 2)), allp.max(axis=(0, 2))
    size = float(max((hi - lo).max(), 1e-3))
    rest = 0.12 * size
    # one displacement scale for every motion, so that their springs compare
    exaggerate = min(_auto_exaggeration(sys_, tr, tk, rest) for sys_, tr, tk, _ in motions)
    scenes = [_scene(sys_, p, layout, (0, 1, 2), rest_length=rest, exaggerate=exaggerate)
              for (sys_, *_), (p, layout) in zip(motions, frames_pts)]
    styles = [m[3] for m in motions]

    def traces(k):
        return [t for s, st in zip(scenes, styles) for t in _frame_traces(s, k, st)]

    names = [f"{t:.3f}" for t in times]
    frames = [dict(data=traces(k), name=names[k]) for k in range(n)]
    step_ms = 1000.0 * (t1 - t0) / (n - 1) if n > 1 else 40.0
    still = dict(mode="immediate", frame=dict(duration=0, redraw=True), transition=dict(duration=0))
    # equal scale on the three axes: a cube around everything drawn, padded for the springs
    centre, half = (lo + hi) / 2, 0.5 * size + 0.15 * size + rest
    up = next((u for u in (_up(m[0]) for m in motions) if u is not None), np.array([0.0, 0.0, 1.0]))
    notes = ([f"springs: rest drawn {rest:.2g} m, displacement ×{exaggerate:g}"] if any(s.springs for s in scenes)
             else []) + list(notes)
    # plain dicts, checked by plotly once (the first frame) rather than per frame: validating every
    # frame's traces took most of the time
    fig = go.Figure(data=traces(0))
    fig = go.Figure(data=fig.data, frames=frames, _validate=False)
    fig.update_layout(
        title=dict(text=f"{heading}<br><sup>{'; '.join(notes)}</sup>" if notes else heading),
        scene=dict(aspectmode="cube", camera=dict(up=dict(zip("xyz", up.tolist())),
                                                  eye=dict(zip("xyz", _eye(up).tolist()))),
                   **{f"{a}axis": dict(range=[centre[i] - half, centre[i] + half], title=f"{a} [m]", autorange=False)
                      for i, a in enumerate("xyz")}),
        uirevision="view", height=720, margin=dict(l=0, r=0, t=60, b=0), legend=dict(x=0.01, y=0.98),
        updatemenus=[dict(type="buttons", direction="left", x=0.05, y=0.02, xanchor="left", yanchor="bottom",
                          showactive=False, buttons=[
                              dict(label="play", method="animate",
                                   args=[None, dict(frame=dict(duration=step_ms, redraw=True), fromcurrent=True,
                                                    transition=dict(duration=0))]),
                              dict(label="pause", method="animate", args=[[None], still])])],
        sliders=[dict(active=0, x=0.2, len=0.78, y=0.02, yanchor="bottom",
                      currentvalue=dict(prefix="t = ", suffix=" s"),
                      # many steps' labels would overlap: the current time is shown above instead
                      font=dict(color="rgba(0,0,0,0)" if n > 15 else "#444"),
                      steps=[dict(label=f"{t:.2f}", method="animate", args=[[names[k]], still])
                             for k, t in enumerate(times)])],
    )
    return fig


def view3d_html(system: System, traj: Trajectory, *, reference: Trajectory | None = None, fps: int = 25,
                max_frames: int = 200, title: str | None = None, full_html: bool = True) -> str:
    """The 3D view of ``traj`` (a run of ``system``) as HTML with plotly.js embedded (works offline).

    At most ``max_frames`` frames, ``fps`` per second of simulated time below
    that; ``reference`` is drawn as a ghost.  ``full_html=False`` gives a
    ``<div>`` fragment (still with plotly.js) to place in another page.
    """
    fig = view3d_figure(system, traj, reference=reference, fps=fps, max_frames=max_frames, title=title)
    return figure_html(fig, full_html=full_html)


def figure_html(fig, *, full_html: bool = True) -> str:
    """A view's figure as HTML (the ``<div id="view3d">``), plotly.js embedded: it works offline."""
    return fig.to_html(include_plotlyjs=True, full_html=full_html, div_id=VIEW3D_ID, auto_play=False,
                       config=dict(displaylogo=False, responsive=True))


def write_view3d(system: System, traj: Trajectory, path: str | Path, **options) -> Path:
    """Write :func:`view3d_html` to ``path`` (atomically)."""
    path = Path(path)
    text = view3d_html(system, traj, **options)
    with atomic_output(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return path
