"""Animation of a mechanism with its equipment, from a result (GIF or MP4, headless).

Geometry comes from the model itself: :func:`mechanism_points` builds one
CasADi Function from :func:`equipoise.dynamics.kernel.forward_kinematics`
(``q -> world points``), and :func:`mechanism_frames` evaluates it over every
frame in *one* call of its ``map``.  What is drawn:

* each primary body as rods from its origin (joint) to its children's joints
  and to its sites (to its centre of mass if it has neither), joints as dots;
* a spring-type item (``spring-mass-damper``, ``point-mass-spring``) as a
  zig-zag spring from its site to a mass.  Their displacements are
  millimetres on a metre-sized mechanism, so the spring is drawn with a
  visual rest length ``rest_length`` along its axis and its displacement
  magnified ``exaggerate`` times; both are written on the figure;
* a pendulum as a rod from its site to its bob, a rigid payload as a square at
  its centre of mass, any other item as lines to its masses (true geometry);
* the reference run, when given, as a grey ghost.

Frames are sampled at ``fps`` frames per second of animation, ``speed``
seconds of simulation per second of animation, exactly at the result's
samples where they coincide (else cubic interpolation, :func:`.compare.sample`).
GIFs are rendered by blitting (the axes are drawn once, only the mechanism
per frame) and encoded with Pillow; MP4 uses matplotlib's ffmpeg writer (when
ffmpeg is on ``PATH``).  The file is written atomically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
from matplotlib import animation as mpl_animation
from matplotlib.lines import Line2D

from equipoise.system.assembly import System
from equipoise.dynamics.kernel import forward_kinematics
from equipoise.results.atomic import atomic_output
from equipoise.results.compare import sample
from equipoise.report.plots import color_for, new_figure
from equipoise.results.trajectory import Trajectory

SPRING_KINDS = ("spring-mass-damper", "point-mass-spring")
PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


@dataclass(frozen=True)
class PointLayout:
    """Column ranges of :func:`mechanism_points`'s output (3 × P)."""

    nbodies: int
    nsites: int
    prismatic: tuple[int, ...]  # body index of each prismatic joint's child, in output order

    @property
    def origins(self) -> slice:
        return slice(0, self.nbodies)

    @property
    def coms(self) -> slice:
        return slice(self.nbodies, 2 * self.nbodies)

    @property
    def sites(self) -> slice:
        return slice(2 * self.nbodies, 2 * self.nbodies + self.nsites)

    @property
    def axes(self) -> slice:
        start = 2 * self.nbodies + self.nsites
        return slice(start, start + len(self.prismatic))


def mechanism_points(system: System) -> tuple[ca.Function, PointLayout]:
    """``points(q) -> 3 × P``: body origins, centres of mass, sites and prismatic axes, in world."""
    model = system.model
    q = ca.SX.sym("q", model.nq)
    fk = forward_kinematics(model, q)
    cols = list(fk.p_WB)
    cols += [fk.p_WB[i] + ca.mtimes(fk.R_WB[i], ca.DM(b.inertial.com)) for i, b in enumerate(model.bodies)]
    for s in model.sites:
        i = model.body_index(s.body)
        cols.append(fk.p_WB[i] + ca.mtimes(fk.R_WB[i], ca.DM(s.p_BS)))
    prismatic = tuple(i for i, j in enumerate(model.joints) if j.kind == "prismatic")
    cols += [ca.mtimes(fk.R_WB[i], ca.DM(model.joints[i].axis)) for i in prismatic]
    f = ca.Function("mechanism_points", [q], [ca.horzcat(*cols)], ["q"], ["points"])
    return f, PointLayout(model.nbodies, len(model.sites), prismatic)


def mechanism_frames(system: System, q_frames: np.ndarray) -> tuple[np.ndarray, PointLayout]:
    """World points for every frame: ``(N, 3, P)`` from ``q_frames`` (nq × N), in one mapped call."""
    f, layout = mechanism_points(system)
    q_frames = np.asarray(q_frames, float).reshape(system.nq, -1)
    n = q_frames.shape[1]
    pts = np.asarray(f.map(n)(q_frames), float)  # 3 × (P·N), frame-major blocks
    P = f.size2_out(0)
    return pts.reshape(3, n, P).transpose(1, 0, 2), layout


def coordinate_frames(traj: Trajectory, system: System, times: np.ndarray) -> np.ndarray:
    """The system's coordinates from ``traj`` at ``times`` (nq × N)."""
    names = list(system.coordinate_names)
    missing = [c for c in names if c not in traj]
    if missing:
        raise KeyError(f"the result lacks coordinates {missing} of the model "
                       f"(its columns are {traj.names}); was it made with another model?")
    got = sample(traj, times, names)
    return np.vstack([got[c] for c in names])


@dataclass(frozen=True)
class _Scene:
    """Drawing data for all frames, on the plane's axes (two for the GIF, all three for the 3D view), for one run."""

    rods: list  # list of (N, 2, 2) arrays: segment endpoints per frame
    joints: np.ndarray  # (N, 2, J)
    springs: list  # (name, anchor (N,2), mass (N,2), mass_kg)
    lines: list  # (anchor (N,2), end (N,2)) true-geometry equipment lines
    blobs: list  # (position (N,2), mass_kg, marker)


def _scene(system: System, pts: np.ndarray, layout: PointLayout, plane: tuple[int, int], *,
           rest_length: float, exaggerate: float) -> _Scene:
    model = system.model
    axes = list(plane)
    P2 = pts[:, axes, :]  # (N, len(plane), P)
    prim = {bb.name for bb in system.primary.bodies}
    site_index = {s.name: k for k, s in enumerate(model.sites)}
    rods, joint_idx = [], []
    for i, body in enumerate(model.bodies):
        if body.name not in prim:
            continue
        joint_idx.append(i)
        ends = [layout.origins.start + c for c, j in enumerate(model.joints)
                if j.parent == body.name and model.bodies[c].name in prim]
        ends += [layout.sites.start + site_index[s.name] for s in model.sites if s.body == body.name]
        if not ends:
            ends = [layout.coms.start + i]
        for e in ends:
            rods.append(np.stack([P2[:, :, i], P2[:, :, e]], axis=1))
    springs, lines, blobs = [], [], []
    for item in system.equipment:
        site = P2[:, :, layout.sites.start + site_index[item.site]]
        idx = [i for i, bb in enumerate(model.bodies) if bb.name.startswith(item.name + ".")]
        massive = [i for i in idx if model.bodies[i].inertial.mass > 0]
        if item.kind in SPRING_KINDS and massive:
            k_axis = layout.prismatic.index(idx[0])
            u = pts[:, axes, layout.axes.start + k_axis]  # first prismatic axis, projected
            for i in massive:
                d = P2[:, :, layout.coms.start + i] - site
                mass_pos = site + rest_length * u + exaggerate * d
                springs.append((item.name, site, mass_pos, model.bodies[i].inertial.mass))
        else:
            marker = "s" if item.kind == "rigid-payload" else "o"
            for i in massive:
                com = P2[:, :, layout.coms.start + i]
                lines.append((site, com))
                blobs.append((com, model.bodies[i].inertial.mass, marker))
    return _Scene(rods, P2[:, :, joint_idx], springs, lines, blobs)


def _zigzag(p0: np.ndarray, p1: np.ndarray, coils: int = 7, width: float = 0.04) -> np.ndarray:
    """A zig-zag polyline from ``p0`` to ``p1`` (2D), ``width`` relative to the spring's length."""
    d = p1 - p0
    L = float(np.hypot(*d))
    if L < 1e-12:
        return np.stack([p0, p1])
    n = np.array([-d[1], d[0]]) / L
    s = np.linspace(0.0, 1.0, 2 * coils + 3)
    off = np.zeros_like(s)
    off[2:-2:2], off[3:-2:2] = 1.0, -1.0
    amp = max(width * L, 0.0)
    return p0 + s[:, None] * d + (off * amp)[:, None] * n


def _auto_plane(pts: np.ndarray) -> tuple[int, int]:
    ext = pts.max(axis=(0, 2)) - pts.min(axis=(0, 2))
    if ext[2] <= 1e-9 * max(1.0, ext.max()):
        return PLANES["xy"]
    a, b = sorted(np.argsort(ext)[-2:])
    return int(a), int(b)


def _nice_factor(x: float) -> float:
    """The largest of 1, 2, 5, 10, 20, ... not above ``x`` (at least 1)."""
    if x <= 1:
        return 1.0
    e = math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * 10 ** e <= x:
            return float(m * 10 ** e)
    return 1.0


def _auto_exaggeration(system: System, traj: Trajectory, times: np.ndarray, rest: float) -> float:
    """A round factor that makes the largest spring displacement about a third of the drawn rest length."""
    disp = 0.0
    for item in system.equipment:
        if item.kind in SPRING_KINDS:
            s = sample(traj, times, list(item.coordinate_names))
            disp = max(disp, float(np.max(np.linalg.norm(np.vstack(list(s.values())), axis=0))))
    return _nice_factor(rest / (3 * disp)) if disp > 0 else 1.0


def animate(system: System, traj: Trajectory, path: str | Path, *, reference: Trajectory | None = None,
            fps: int = 25, speed: float = 1.0, plane: str | None = None, exaggerate: float | None = None,
            dpi: int = 80, title: str | None = None, label: str = "equipoise") -> Path:
    """Write an animation of ``traj`` (a run of ``system``) to ``path`` (``.gif`` or ``.mp4``).

    ``reference`` is drawn as a ghost.  ``plane`` is ``"xy"``, ``"xz"`` or
    ``"yz"`` (default: ``xy`` for planar motion, else the two axes of largest
    extent).  ``exaggerate`` magnifies spring displacements (default: chosen
    so that the largest is about a third of the drawn rest length; 1 if they
    are visible as they are).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: animations are .gif or .mp4")
    if suffix == ".mp4" and not mpl_animation.writers.is_available("ffmpeg"):
        raise RuntimeError("MP4 needs ffmpeg on PATH; write a .gif instead")
    if not (fps >= 1 and speed > 0 and math.isfinite(speed)):
        raise ValueError(f"need fps >= 1 and a finite speed > 0, got fps={fps}, speed={speed}")
    t0, t1 = float(traj.time[0]), float(traj.time[-1])
    n = int(math.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    times = t0 + np.arange(n) * (speed / fps)
    pts, layout = mechanism_frames(system, coordinate_frames(traj, system, times))
    ghost_pts = None
    if reference is not None:
        ghost_pts, _ = mechanism_frames(system, coordinate_frames(reference, system, times))
    pl = PLANES[plane] if plane is not None else _auto_plane(pts)
    allp = pts if ghost_pts is None else np.concatenate([pts, ghost_pts], axis=2)
    lo, hi = allp[:, pl, :].min(axis=(0, 2)), allp[:, pl, :].max(axis=(0, 2))
    size = float(max((hi - lo).max(), 1e-3))
    rest = 0.12 * size
    if exaggerate is None:
        exaggerate = _auto_exaggeration(system, traj, times, rest)
    scene = _scene(system, pts, layout, pl, rest_length=rest, exaggerate=exaggerate)
    ghost = None if ghost_pts is None else _scene(system, ghost_pts, layout, pl, rest_length=rest,
                                                  exaggerate=exaggerate)
    fig = new_figure(figsize=(5.2, 5.2))  # its own Agg canvas: the user's backend is left alone
    ax = fig.subplots()
    pad = 0.15 * size + rest
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[pl[0]]} [m]")
    ax.set_ylabel(f"{'xyz'[pl[1]]} [m]")
    ax.grid(alpha=0.25)
    ax.set_title(title or traj.meta.get("model", "mechanism"), fontsize=10)
    colour = color_for(label)
    artists = _artists(ax, scene, colour=colour, ghost=False)
    ghost_artists = _artists(ax, ghost, colour="0.5", ghost=True) if ghost else None
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    handles = [Line2D([], [], color=colour, lw=3, label=label)]
    if ghost:
        handles.append(Line2D([], [], color="0.5", alpha=0.5, lw=3, label="reference (ghost)"))
    note = f"springs: rest drawn {rest:.2g} m, displacement ×{exaggerate:g}" if scene.springs else None
    ax.legend(handles=handles, loc="lower left", fontsize=7.5, title=note, title_fontsize=7.5)

    def update(k):
        _update(artists, scene, k)
        if ghost_artists:
            _update(ghost_artists, ghost, k)
        clock.set_text(f"t = {times[k]:.2f} s")

    dynamic = _all(artists) + (_all(ghost_artists) if ghost_artists else []) + [clock]
    with atomic_output(path) as tmp:
        if suffix == ".gif":
            _write_gif(fig, dynamic, update, n, fps, tmp, dpi)
        else:
            anim = mpl_animation.FuncAnimation(fig, lambda k: update(k) or [], frames=n, blit=False)
            anim.save(str(tmp), writer=mpl_animation.FFMpegWriter(fps=fps), dpi=dpi)
    return path


def _write_gif(fig, dynamic: list, update, n: int, fps: int, path: Path, dpi: int) -> None:
    """Render ``n`` frames by blitting (the axes, ticks and labels are drawn once) and save a GIF with Pillow."""
    from PIL import Image

    fig.set_dpi(dpi)
    for a in dynamic:
        a.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    frames, palette = [], None
    for k in range(n):
        update(k)
        canvas.restore_region(background)
        for a in dynamic:
            fig.draw_artist(a)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
        if palette is None:  # one palette for all frames, from the first: small files, no flicker
            palette = rgb.quantize(colors=64, dither=Image.Dither.NONE)
        frames.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=max(int(round(1000 / fps)), 20), loop=0, optimize=False)


def _all(art: dict) -> list:
    out = list(art["rods"]) + [art["joints"]] + list(art["lines"]) + list(art["blobs"])
    for coil, mass in art["springs"]:
        out += [coil, mass]
    return out


def _artists(ax, scene: _Scene, *, colour, ghost: bool) -> dict:
    alpha, lw = (0.35, 5.0) if ghost else (1.0, 4.0)
    mass_colour, coil_colour = (colour, colour) if ghost else ("#c0392b", "0.25")
    rods = [ax.plot([], [], "-", color=colour, lw=lw, alpha=alpha, solid_capstyle="round")[0] for _ in scene.rods]
    joints = ax.plot([], [], "o", color="white", mec=colour, ms=6, alpha=alpha, zorder=3)[0]
    springs = [(ax.plot([], [], "-", color=coil_colour, lw=1.2, alpha=alpha)[0],
                ax.plot([], [], "o", color=mass_colour, ms=6 + 10 * m ** (1 / 3), alpha=alpha, zorder=4)[0])
               for _, _, _, m in scene.springs]
    lines = [ax.plot([], [], "-", color=colour, lw=1.5, alpha=alpha)[0] for _ in scene.lines]
    blobs = [ax.plot([], [], mk, color=mass_colour, ms=6 + 10 * m ** (1 / 3), alpha=alpha, zorder=4)[0]
             for _, m, mk in scene.blobs]
    return {"rods": rods, "joints": joints, "springs": springs, "lines": lines, "blobs": blobs}


def _update(art: dict, scene: _Scene, k: int) -> None:
    for line, seg in zip(art["rods"], scene.rods):
        line.set_data(seg[k, :, 0], seg[k, :, 1])
    art["joints"].set_data(scene.joints[k, 0], scene.joints[k, 1])
    for (coil, mass), (_, anchor, pos, _) in zip(art["springs"], scene.springs):
        z = _zigzag(anchor[k], pos[k])
        coil.set_data(z[:, 0], z[:, 1])
        mass.set_data([pos[k, 0]], [pos[k, 1]])
    for line, (p0, p1) in zip(art["lines"], scene.lines):
        line.set_data([p0[k, 0], p1[k, 0]], [p0[k, 1], p1[k, 1]])
    for blob, (pos, _, _) in zip(art["blobs"], scene.blobs):
        blob.set_data([pos[k, 0]], [pos[k, 1]])
