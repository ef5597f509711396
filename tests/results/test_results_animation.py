"""The animation's geometry against the closed-form kinematics of the planar chain; the GIF itself."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib import animation as mpl_animation
from PIL import Image, ImageChops

from equipoise.report.animation import animate, mechanism_frames

from results_runs import short_run

L1, L2 = 1.2, 0.9  # two-link-smd (Table 3-1)


def test_points_match_closed_form_kinematics():
    case, tr = short_run("two-link-smd")
    model = case.system.model
    k = np.arange(0, len(tr), 25)
    q = np.vstack([tr[c][k] for c in case.system.coordinate_names])
    pts, layout = mechanism_frames(case.system, q)
    assert pts.shape == (k.size, 3, layout.axes.stop)
    th1, th2, r = q
    c1, s1, c12, s12 = np.cos(th1), np.sin(th1), np.cos(th1 + th2), np.sin(th1 + th2)
    tip2 = np.stack([L1 * c1 + L2 * c12, L1 * s1 + L2 * s12, 0 * c1], axis=1)
    # site tip2, the link-2 joint and the mass (the spring runs along link 2: the site's x axis)
    s_idx = [s.name for s in model.sites].index("tip2")
    np.testing.assert_allclose(pts[:, :, layout.sites.start + s_idx], tip2, atol=1e-12)
    i2 = model.body_index("link2")
    np.testing.assert_allclose(pts[:, :, layout.origins.start + i2],
                               np.stack([L1 * c1, L1 * s1, 0 * c1], axis=1), atol=1e-12)
    im = model.body_index("smd.mass")
    mass = tip2 + r[:, None] * np.stack([c12, s12, 0 * c12], axis=1)
    np.testing.assert_allclose(pts[:, :, layout.coms.start + im], mass, atol=1e-12)
    np.testing.assert_allclose(pts[:, :, layout.axes.start], np.stack([c12, s12, 0 * c12], axis=1), atol=1e-12)


def test_gif_has_the_frames_it_should_and_the_mechanism_moves(tmp_path):
    case, tr = short_run("two-link-smd")
    ghost = short_run("two-link-smd", method="euler", dt=0.01)[1]
    fps, speed = 10, 0.5
    p = animate(case.system, tr, tmp_path / "a.gif", reference=ghost, fps=fps, speed=speed)
    im = Image.open(p)
    t_end = tr.time[-1]
    assert im.n_frames == math.floor(t_end * fps / speed + 1e-9) + 1  # 0.5 s at 20 frames per simulated s
    assert im.info["duration"] == 100 and im.info.get("loop") == 0
    im.seek(0)
    first = im.convert("RGB")
    im.seek(im.n_frames - 1)
    last = im.convert("RGB")
    assert ImageChops.difference(first, last).getbbox() is not None
    assert [f.name for f in tmp_path.iterdir()] == ["a.gif"]  # written atomically, no debris


@pytest.mark.parametrize("name", ["one-link", "one-link-smd"])
def test_every_builtin_case_animates(name, tmp_path):
    case, tr = short_run(name)
    p = animate(case.system, tr, tmp_path / f"{name}.gif", fps=8)
    assert Image.open(p).n_frames == 5


def test_animation_refuses_a_result_of_another_model(tmp_path):
    case, _ = short_run("two-link-smd")
    with pytest.raises(KeyError, match="theta2"):
        animate(case.system, short_run("one-link-smd")[1], tmp_path / "x.gif")
    with pytest.raises(ValueError, match=".gif or .mp4"):
        animate(case.system, short_run("two-link-smd")[1], tmp_path / "x.avi")


def test_mp4_needs_ffmpeg(tmp_path):
    case, tr = short_run("one-link")
    if mpl_animation.writers.is_available("ffmpeg"):
        assert animate(case.system, tr, tmp_path / "a.mp4", fps=5).stat().st_size > 0
    else:
        with pytest.raises(RuntimeError, match="ffmpeg"):
            animate(case.system, tr, tmp_path / "a.mp4")
