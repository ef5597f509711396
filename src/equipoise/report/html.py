"""Self-contained HTML reports: ``DIR/report.html``, every image embedded.

A report is a title and a list of :class:`Section`; a section holds blocks:
:class:`Text`, :class:`KeyValues` (what was run and with which options),
:class:`Table` (key numbers), :class:`Image` (a PNG/GIF file or a matplotlib
figure; an MP4 becomes a ``<video>``), :class:`Links` (files beside the
report) and :class:`Html` (a fragment equipoise made, such as an interactive
3D view).  Images are embedded as base64 ``data:`` URIs, so the one file can
be mailed or archived; links to the run's data files are relative.

:func:`write_report` is generic: ``simulate``, ``study`` and ``predict`` each
build their own sections.  A small script at the end of the page checks, once
the page has loaded, that every image decoded; it writes the count into the
element ``#image-status`` (``data-total``, ``data-broken``), which the test
suite reads from headless Chromium.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence, Union

from equipoise.results.atomic import atomic_write_text
from equipoise.results.trajectory import package_versions

MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg",
        ".svg": "image/svg+xml", ".mp4": "video/mp4"}


@dataclass(frozen=True)
class Text:
    text: str


@dataclass(frozen=True)
class KeyValues:
    """A two-column table of settings; nested mappings are flattened to dotted keys."""

    items: Mapping
    caption: str = ""


@dataclass(frozen=True)
class Table:
    columns: Sequence[str]
    rows: Sequence[Sequence]
    caption: str = ""


@dataclass(frozen=True)
class Image:
    """An image file (``.png``, ``.gif``, ...; ``.mp4`` as video) or a matplotlib ``Figure``."""

    source: object
    caption: str = ""


@dataclass(frozen=True)
class Links:
    """Files beside the report: ``{label: path}``, a path absolute or relative to the report's folder."""

    files: Mapping[str, Union[str, Path]]
    caption: str = ""


@dataclass(frozen=True)
class Html:
    """A fragment of HTML made by equipoise itself (an interactive view), placed as it is."""

    fragment: str
    caption: str = ""


Block = Union[Text, KeyValues, Table, Image, Links, Html]


@dataclass(frozen=True)
class Section:
    heading: str
    blocks: Sequence[Block] = field(default_factory=tuple)


def fmt(v) -> str:
    """A number or value as a short string for a table cell."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


def _flatten(d: Mapping, prefix: str = "") -> list[tuple[str, object]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out += _flatten(v, key + ".")
        else:
            out.append((key, v))
    return out


def _data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _image_html(block: Image, n: int) -> str:
    src = block.source
    if hasattr(src, "savefig"):  # a matplotlib Figure
        from equipoise.report.plots import figure_png

        data, mime = figure_png(src), "image/png"
    else:
        path = Path(src)
        mime = MIME.get(path.suffix.lower())
        if mime is None:
            raise ValueError(f"{path}: cannot embed '{path.suffix}' (use {', '.join(MIME)})")
        data = path.read_bytes()
    cap = html.escape(block.caption)
    if mime.startswith("video/"):
        media = f'<video id="media-{n}" controls loop muted src="{_data_uri(data, mime)}"></video>'
    else:
        media = f'<img id="media-{n}" alt="{cap or f"figure {n}"}" src="{_data_uri(data, mime)}">'
    return f"<figure>{media}<figcaption>{cap}</figcaption></figure>"


def _table_html(columns: Sequence[str], rows: Sequence[Sequence], caption: str) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in r) + "</tr>" for r in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _block_html(block: Block, out_dir: Path, counter: list[int]) -> str:
    if isinstance(block, Text):
        return "".join(f"<p>{html.escape(p)}</p>" for p in block.text.split("\n\n"))
    if isinstance(block, KeyValues):
        return _table_html(("setting", "value"), _flatten(block.items), block.caption)
    if isinstance(block, Table):
        widths = {len(r) for r in block.rows}
        if widths - {len(block.columns)}:
            raise ValueError(f"table '{block.caption}': rows of {sorted(widths)} cells for "
                             f"{len(block.columns)} columns")
        return _table_html(block.columns, block.rows, block.caption)
    if isinstance(block, Image):
        counter[0] += 1
        return _image_html(block, counter[0])
    if isinstance(block, Links):
        items = []
        for label, p in block.files.items():
            rel = os.path.relpath(Path(p).resolve(), out_dir.resolve()) if Path(p).is_absolute() else str(p)
            href = Path(rel).as_posix()
            items.append(f'<li><a href="{html.escape(href)}">{html.escape(str(label))}</a></li>')
        cap = f"<p>{html.escape(block.caption)}</p>" if block.caption else ""
        return f"{cap}<ul>{''.join(items)}</ul>"
    if isinstance(block, Html):
        cap = f"<figcaption>{html.escape(block.caption)}</figcaption>" if block.caption else ""
        return f"<figure>{block.fragment}{cap}</figure>"
    raise TypeError(f"not a report block: {type(block).__name__}")


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #ddd;padding-bottom:.2em;
margin-top:1.8em}
.subtitle{color:#555;margin-top:0}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}caption{text-align:left;font-weight:600;
padding:.3em 0}
th,td{border:1px solid #ddd;padding:.25em .6em;text-align:left;font-variant-numeric:tabular-nums}
th{background:#f4f4f4}
figure{margin:1em 0}figure img,figure video{max-width:100%;border:1px solid #eee}
figcaption{color:#555;font-size:.9em}
footer{margin-top:3em;color:#777;font-size:.8em;border-top:1px solid #ddd;padding-top:.5em}
"""

_CHECK = """
<script>
window.addEventListener("load", function () {
  var media = Array.prototype.slice.call(document.querySelectorAll("img"));
  var broken = media.filter(function (m) { return !(m.complete && m.naturalWidth > 0); });
  var el = document.getElementById("image-status");
  el.dataset.total = String(media.length);
  el.dataset.broken = String(broken.length);
  el.dataset.brokenIds = broken.map(function (m) { return m.id; }).join(",");
  el.textContent = broken.length ? (broken.length + " of " + media.length + " images failed to load: " +
      el.dataset.brokenIds) : ("all " + media.length + " images loaded");
});
</script>
"""


def render_report(out_dir: str | Path, title: str, sections: Sequence[Section], *, subtitle: str = "") -> str:
    """The report's HTML text (see :func:`write_report`)."""
    out_dir = Path(out_dir)
    counter = [0]
    parts = [f"<h1>{html.escape(title)}</h1>"]
    if subtitle:
        parts.append(f'<p class="subtitle">{html.escape(subtitle)}</p>')
    for sec in sections:
        parts.append(f"<section><h2>{html.escape(sec.heading)}</h2>")
        parts += [_block_html(b, out_dir, counter) for b in sec.blocks]
        parts.append("</section>")
    versions = ", ".join(f"{k} {v}" for k, v in package_versions().items())
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts.append(f'<footer>written by equipoise ({html.escape(versions)}) on {stamp}. '
                 f'<span id="image-status" data-total="" data-broken="">images not checked '
                 f'(scripts disabled)</span></footer>')
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(parts) + _CHECK + "</body></html>\n")


def write_report(out_dir: str | Path, title: str, sections: Sequence[Section], *, subtitle: str = "",
                 filename: str = "report.html") -> Path:
    """Write ``out_dir/report.html`` (self-contained, atomically) and return its path."""
    out_dir = Path(out_dir)
    return atomic_write_text(out_dir / filename, render_report(out_dir, title, sections, subtitle=subtitle))
