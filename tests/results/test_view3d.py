"""The interactive 3D view: its figure has a frame per sampled time and a slider, and it draws in Chromium.

Headless Chromium renders WebGL with SwiftShader (software), offline from the
one file.  A script appended to a copy of the page waits for plotly, renders
the 3D scene to an image and counts its colours, then moves the slider the
way a click does (``Plotly.animate`` with the step's own arguments) and checks
that the drawn points and the slider's position changed.  The result comes
back through ``--dump-dom``.
"""

from __future__ import annotations

import html
import json
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("plotly")

from equipoise.equipment.types import PointMassSpring  # noqa: E402
from equipoise.errors import IncompatibleRunsError  # noqa: E402
from equipoise.model.human import human  # noqa: E402
from equipoise.report.view3d import overlay_figure, view3d_figure, write_view3d  # noqa: E402
from equipoise.results.trajectory import Trajectory  # noqa: E402
from equipoise.system.assembly import assemble  # noqa: E402

from results_runs import short_run  # noqa: E402
from test_results_report import chromium  # noqa: E402

FLAGS = ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         "--virtual-time-budget=60000", "--window-size=900,760"]

PROBE = """<pre id="view3d-status">pending</pre><script>
(async () => {
  const out = document.getElementById("view3d-status");
  // WebGL work runs in real time while headless virtual time skips idle gaps: ticking keeps the page alive
  const alive = setInterval(() => {}, 5);
  try {
    const gd = document.getElementById("view3d");
    for (let i = 0; i < 200 && !(gd && gd._fullLayout && gd._fullLayout.scene); i++)
      await new Promise(r => setTimeout(r, 50));
    const webgl = [...document.querySelectorAll("canvas")].some(
      c => c.getContext("webgl") || c.getContext("webgl2") || c.getContext("experimental-webgl"));
    async function colours() {
      const url = await Plotly.toImage(gd, {format: "png", width: 300, height: 300});
      const img = new Image(); img.src = url; await img.decode();
      const c = document.createElement("canvas"); c.width = 300; c.height = 300;
      const g = c.getContext("2d"); g.drawImage(img, 0, 0);
      const px = g.getImageData(0, 0, 300, 300).data, seen = new Set();
      for (let i = 0; i < px.length; i += 4) seen.add((px[i] << 16) | (px[i + 1] << 8) | px[i + 2]);
      return {n: seen.size, url: url};
    }
    const before = await colours();
    const x0 = Array.from(gd.data[0].x);
    const bodies = gd.data.map((d, i) => [d.name, i]).filter(([n]) => n.endsWith("body"));
    const body0 = bodies.map(([, i]) => JSON.stringify(Array.from(gd.data[i].x)));
    const steps = gd._fullLayout.sliders[0].steps, k = steps.length - 1;
    await Plotly.animate(gd, ...steps[k].args);
    const after = await colours();
    out.textContent = JSON.stringify({
      webgl: webgl, colours: before.n, colours_after: after.n, image_changed: before.url !== after.url,
      frames: gd._transitionData._frames.length, steps: steps.length,
      active: gd._fullLayout.sliders[0].active, target: k,
      moved: JSON.stringify(Array.from(gd.data[0].x)) !== JSON.stringify(x0),
      bodies: bodies.map(([n]) => n),
      bodies_moved: bodies.map(([, i], j) => JSON.stringify(Array.from(gd.data[i].x)) !== body0[j]),
      legend: gd._fullLayout.showlegend !== false ? gd.data.filter(d => d.showlegend !== false).map(d => d.name) : []});
  } catch (e) { out.textContent = "error: " + e; }
  clearInterval(alive);
})();
</script>"""


def _human_run():
    body = human(height=1.75, mass=70.0, sex="female", plane="3d", base="pelvis")
    system = assemble(body, [PointMassSpring("pack", "back", mass=15.0, k=[3000.0, 2500.0, 2000.0],
                                             c=[60.0, 50.0, 40.0])])
    t = np.linspace(0.0, 1.0, 51)
    # a made-up but smooth motion of every coordinate: the view needs only the coordinates' columns
    cols = {c: 0.3 * np.sin(2 * np.pi * t + i) for i, c in enumerate(system.coordinate_names)}
    cols.update({c: 0.01 * np.sin(6 * t) for c in system.coordinate_names if c.startswith("pack.")})
    return system, Trajectory(t, cols, meta={"model": "de Leva 3D + backpack"})


def test_the_figure_has_a_frame_per_time_a_slider_and_play():
    case, tr = short_run("two-link-smd")
    fig = view3d_figure(case.system, tr, reference=tr, fps=20)
    n = 11  # 0.5 s at 20 frames per second, both ends
    assert len(fig.frames) == n and len(fig.layout.sliders[0].steps) == n
    assert [s.args[0][0] for s in fig.layout.sliders[0].steps] == [f.name for f in fig.frames]
    assert [b.label for b in fig.layout.updatemenus[0].buttons] == ["play", "pause"]
    assert len(fig.data) == 8 and fig.data[4].opacity < 1  # the run, then its ghost
    # the first frame is the initial state: the spring's mass sits at the model's point, as the GIF draws it
    body = np.array([fig.data[0].x, fig.data[0].y], float)
    assert np.isfinite(body[:, 0]).all() and body[0, 0] == pytest.approx(0.0)
    assert fig.frames[-1].data[0].x != fig.frames[0].data[0].x  # the body moves


def test_a_3d_human_with_a_backpack():
    system, tr = _human_run()
    fig = view3d_figure(system, tr, max_frames=12)
    assert len(fig.frames) == 12 and len(fig.layout.sliders[0].steps) == 12
    z = np.array([v for v in fig.data[0].y if v is not None])  # gravity −y: height is y
    assert z.max() - z.min() > 1.2  # a standing human's extent
    assert list(fig.data[3].text) == ["15 kg"]  # the backpack's mass, drawn as a marker on its spring
    cube = [fig.layout.scene[a].range for a in ("xaxis", "yaxis", "zaxis")]
    assert len({round(r[1] - r[0], 9) for r in cube}) == 1 and fig.layout.scene.aspectmode == "cube"


def _probe(page: Path, tmp: Path) -> dict:
    text = page.read_text(encoding="utf-8")
    assert "Plotly" in text and not re.search(r"<script[^>]*\bsrc=", text)  # plotly.js embedded: offline
    probed = tmp / "probed.html"
    probed.write_text(text.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    with tempfile.TemporaryDirectory() as profile:
        out = subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", "--dump-dom", probed.as_uri()],
                             capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr[-2000:]
    m = re.search(r'<pre id="view3d-status">([^<]*)</pre>', out.stdout)
    assert m and m.group(1).startswith("{"), (m and m.group(1), out.stderr[-2000:])
    return json.loads(html.unescape(m.group(1)))


def test_the_view_draws_with_webgl_and_the_slider_moves_it(tmp_path):
    system, tr = _human_run()
    page = write_view3d(system, tr, tmp_path / "view3d.html", max_frames=12)
    s = _probe(page, tmp_path)
    assert s["webgl"] and s["frames"] == 12 and s["steps"] == 12, s
    assert s["colours"] > 20, s  # a blank scene is one or two colours
    assert s["active"] == s["target"] and s["moved"] and s["image_changed"], s
    assert s["bodies"] == ["body"] and s["bodies_moved"] == [True], s


def test_the_probe_sees_a_blank_page(tmp_path):
    page = tmp_path / "blank.html"
    page.write_text('<html><body><div id="view3d"></div></body></html>')
    out = tmp_path / "probed.html"
    out.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    with tempfile.TemporaryDirectory() as profile:
        got = subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", "--dump-dom", out.as_uri()],
                             capture_output=True, text=True, timeout=180)
    assert re.search(r'<pre id="view3d-status">error: ', got.stdout), got.stdout[-500:]


def test_the_run_folder_holds_the_view_and_its_report_links_to_it(tmp_path):
    from equipoise.report.rundir import write_run
    from equipoise.results.runfolder import verify_run_folder

    case, tr = short_run("two-link-smd")
    files = write_run(tr, tmp_path / "run", system=case.system)
    page = files["view3d"]
    assert page.name == "view3d.html" and "view3d.html" in verify_run_folder(tmp_path / "run")["files"]
    report = files["report"].read_text()
    assert '<a href="view3d.html">interactive 3D view</a>' in report
    assert "Plotly" not in report and len(report) < page.stat().st_size / 10  # the report stays small
    none = write_run(tr, tmp_path / "quiet", system=case.system, animation=False)
    assert "view3d" not in none


def test_inspect_out_writes_the_model_at_its_reference_pose(tmp_path):
    from typer.testing import CliRunner

    from equipoise.cli.app import app

    res = CliRunner().invoke(app, ["inspect", "human-male-3d", "--out", str(tmp_path / "v")])
    assert res.exit_code == 0, res.output
    page = tmp_path / "v" / "view3d.html"
    assert f"3D view: {page}" in res.output.replace("\n", "")
    assert "human-male-3d at its reference pose" in page.read_text()


def _lift_runs(T_a=1.5, T_b=1.2):
    """The box lift's body without and with its sprung backpack, on two time grids of two lengths."""
    from equipoise.prediction.human_tasks import lift_system

    def run(system, T, n, phase):
        t = np.linspace(0.0, T, n)
        cols = {c: 0.4 * np.sin(np.pi * t / T + i + phase) for i, c in enumerate(system.coordinate_names)}
        cols.update({c: 0.01 * np.sin(6 * t) for c in system.coordinate_names if c.startswith("backpack.")})
        return Trajectory(t, cols)

    a, b = lift_system(equipment="none"), lift_system(equipment="backpack")
    return a, run(a, T_a, 41, 0.0), b, run(b, T_b, 26, 0.5)


def test_the_overlay_draws_both_runs_on_one_time_base():
    a, tr_a, b, tr_b = _lift_runs()
    fig = overlay_figure(a, tr_a, b, tr_b, labels=("bare", "backpack"), fps=10)
    assert len(fig.frames) == 16 and len(fig.layout.sliders[0].steps) == 16  # 0 to 1.5 s, the longer run
    assert [d.name for d in fig.data][::4] == ["bare: body", "backpack: body"]
    assert {d.legendgroup for d in fig.data[:4]} == {"bare: "} and fig.data[4].line.color != fig.data[0].line.color
    assert list(fig.data[7].text) == ["15 kg", "10 kg"] and list(fig.data[3].text) == ["10 kg"]  # pack, box
    # A is drawn exactly as its own view draws it, at the same times
    own = view3d_figure(a, tr_a, fps=10)
    assert [f.data[0]["x"] for f in fig.frames] == [f.data[0]["x"] for f in own.frames]
    # B ends at 1.2 s: from then on it holds its last pose, while A still moves
    late = [f.data[4]["x"] for f in fig.frames if float(f.name) >= 1.2]
    assert len(late) == 4 and all(x == late[0] for x in late)
    assert fig.frames[-1].data[0]["x"] != fig.frames[-4].data[0]["x"]
    assert "backpack runs 0–1.2 s" in fig.layout.title.text
    # the same run under both labels: both drawn, the legend tells them apart
    same = overlay_figure(a, tr_a, a, tr_a, labels=("run", "run"), max_frames=3)
    assert [d.name for d in same.data][::4] == ["A run: body", "B run: body"]
    assert same.data[0].x == same.data[4].x


def test_the_overlay_refuses_bodies_that_cannot_share_a_view():
    import dataclasses

    a, tr_a, b, tr_b = _lift_runs()
    sideways = assemble(dataclasses.replace(b.primary, gravity=np.array([0.0, 0.0, -9.81])), list(b.equipment))
    with pytest.raises(IncompatibleRunsError, match="gravity points along"):
        overlay_figure(a, tr_a, sideways, tr_b)
    with pytest.raises(IncompatibleRunsError, match=r"B lacks its model's coordinates \['backpack.x'"):
        overlay_figure(a, tr_a, b, tr_a)  # A's motion has no backpack coordinates


def test_the_compare_report_draws_both_motions_and_the_slider_moves_both(tmp_path):
    from equipoise.report.compare_runs import Comparison, joint_stats, write_comparison

    a, tr_a, b, tr_b = _lift_runs(0.4, 0.3)  # short: each frame costs the software renderer
    runs = [Trajectory(tr.time, {**tr.columns, **{f"tau_{c}": 10 * tr[c] for c in system.primary.coordinate_names}})
            for system, tr in ((a, tr_a), (b, tr_b))]
    c = Comparison("bare", "backpack", *runs, *map(joint_stats, runs))
    page = write_comparison(c, tmp_path / "cmp", systems=(a, b)) / "report.html"
    assert page.read_text(encoding="utf-8").count('id="view3d"') == 1
    s = _probe(page, tmp_path)
    assert s["webgl"] and s["frames"] == s["steps"] == 11, s  # 0.4 s at 25 frames per second, both ends
    assert s["colours"] > 20 and s["image_changed"] and s["active"] == s["target"], s
    assert s["bodies"] == ["bare: body", "backpack: body"] and s["bodies_moved"] == [True, True], s
    assert {"bare: body", "backpack: body", "backpack: equipment masses"} <= set(s["legend"]), s
