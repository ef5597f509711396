"""The HTML report is self-contained and renders in headless Chromium with every image loaded.

Chromium (Debian package ``chromium``) loads the page from disk with the
network off; the page's own script counts images that failed to decode into
``#image-status``, which ``--dump-dom`` gives back.  A deliberately broken
image shows that the check can fail.  Without Chromium the test fails under
CI (``CI`` set, as ``.ci/run`` does) and is skipped, with the reason, locally.
"""

from __future__ import annotations

import base64
import html.parser
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from equipoise.report.html import Image, KeyValues, Links, Section, Table, Text, render_report, write_report
from equipoise.report.rundir import write_run

from results_runs import short_run

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run", "--virtual-time-budget=10000"]


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        msg = "headless Chromium is not installed (Debian: apt-get install -y chromium)"
        if os.environ.get("CI"):
            pytest.fail(msg + "; CI must check that the report renders")
        pytest.skip(msg + "; set CI=1 to make this a failure")
    return exe


def rendered_status(report: Path) -> dict:
    """Open ``report`` in headless Chromium; the ``#image-status`` element's data after the page loaded."""
    with tempfile.TemporaryDirectory() as profile:
        out = subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--dump-dom",
                              report.resolve().as_uri()], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    m = re.search(r'<span id="image-status"([^>]*)>([^<]*)</span>', out.stdout)
    assert m, "the rendered page has no #image-status element"
    attrs = dict(re.findall(r'(data-[\w-]+)="([^"]*)"', m.group(1)))
    return {**attrs, "text": m.group(2)}


class _Srcs(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.hrefs = [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "src" in a:
            self.srcs.append(a["src"])
        if tag == "a":
            self.hrefs.append(a["href"])


def parse(text: str) -> _Srcs:
    p = _Srcs()
    p.feed(text)
    return p


def test_run_report_embeds_everything_and_renders_in_chromium(tmp_path):
    case, tr = short_run("two-link-smd")
    files = write_run(tr, tmp_path / "run", system=case.system)
    text = files["report"].read_text()
    doc = parse(text)
    # coordinates, equipment loads and the animation, all embedded: nothing is fetched from elsewhere
    assert len(doc.srcs) == 3 and all(s.startswith("data:image/") for s in doc.srcs)
    assert any(s.startswith("data:image/gif;base64,") for s in doc.srcs)
    for href in doc.hrefs:  # links only to the run's own files, relative
        assert (tmp_path / "run" / href).exists(), href
    for needle in ("What was run", "Key numbers", "energy balance", "two-link+smd", "cvodes"):
        assert needle in text
    status = rendered_status(files["report"])
    assert status["data-total"] == "3" and status["data-broken"] == "0", status


def test_the_render_check_catches_a_broken_image(tmp_path):
    good = tmp_path / "good.png"
    good.write_bytes(base64.b64decode(
        "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="))
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n this is not an image")
    report = write_report(tmp_path, "broken", [Section("figures", [Image(good, "fine"), Image(bad, "broken")])])
    status = rendered_status(report)
    assert status["data-total"] == "2" and status["data-broken"] == "1", status
    assert status["data-broken-ids"] == "media-2"


def test_blocks_render_and_escape(tmp_path):
    text = render_report(tmp_path, "a <title>", [
        Section("s & t", [Text("one\n\ntwo <b>"), KeyValues({"a": {"b": 1.5, "c": [1, 2]}}, "opts"),
                          Table(("x", "y"), [(1, 2.0)], "tab"), Links({"data": "trajectory.csv"})])])
    assert "a &lt;title&gt;" in text and "two &lt;b&gt;" in text and "s &amp; t" in text
    assert "<td>a.b</td><td>1.5</td>" in text and "<td>a.c</td><td>[1, 2]</td>" in text
    assert '<a href="trajectory.csv">data</a>' in text
    with pytest.raises(ValueError, match="rows of"):
        render_report(tmp_path, "t", [Section("s", [Table(("x", "y"), [(1,)])])])
    with pytest.raises(ValueError, match="cannot embed"):
        render_report(tmp_path, "t", [Section("s", [Image(tmp_path / "x.bmp")])])


def test_the_animation_renders_beside_the_other_files_with_the_same_bytes(tmp_path):
    """write_run's GIF comes from a child process: the same file as animate() here, and its errors are raised
    in the caller (with their own type), not lost with the child."""
    from equipoise.report.animation import animate
    from equipoise.report.rundir import start_animation

    case, tr = short_run("two-link-smd", t_end=0.3)
    files = write_run(tr, tmp_path / "run", system=case.system, title="t")
    here = animate(case.system, tr, tmp_path / "here.gif", title="t")
    assert files["animation"].read_bytes() == here.read_bytes()
    wait = start_animation(case.system, tr, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="animations are .gif or .mp4"):
        wait()
