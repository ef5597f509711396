"""The documentation site builds with warnings as errors, and its problem-file page lists the whole schema."""

import dataclasses
import importlib.util
import os
import re
import subprocess
import sys
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from equipoise.prediction import BSpline, HermiteSimpson, Staggered
from equipoise.prediction.spec import PredictionDocument

ROOT = Path(__file__).resolve().parents[1]
SCHEMA_PAGE = ROOT / "docs" / "api" / "problem-files.md"


def test_mkdocs_strict_build(tmp_path):
    """``mkdocs build --strict``: a docstring or page that mkdocstrings cannot render, or a broken link, fails."""
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings_handlers") is None:
        if os.environ.get("CI"):
            pytest.fail("mkdocs and mkdocstrings[python] are missing: install the docs extra (pip install -e '.[docs]')")
        pytest.skip("the docs extra is not installed (pip install -e '.[docs]')")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    for page in ("simulate", "cosimulate", "drive", "predict", "batch", "load_run", "problem-files"):
        html = (tmp_path / "site" / "api" / page / "index.html").read_text()
        assert "doc-signature" in html or page == "problem-files", page  # the docstrings were rendered
    assert "equipoise.simulation.run.simulate" in (tmp_path / "site" / "api" / "simulate" / "index.html").read_text()


def _nested(annotation, path: str) -> dict[str, object]:
    """The keys inside a field's annotation: through Union and Optional, ``[]`` for a list's items and
    ``<item>`` for a mapping's values."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return _paths(annotation, path + ".")
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is list:
        return _nested(args[0], path + "[]")
    if origin is dict:
        return _nested(args[1], path + ".<item>")
    out = {}
    for a in args:  # Union / Optional / Literal (a Literal's args are values, not types: nothing inside)
        out.update(_nested(a, path))
    return out


def _paths(model: type[BaseModel], prefix: str = "") -> dict[str, object]:
    """Every key a document can hold, dotted, → its default."""
    out = {}
    for name, field in model.model_fields.items():
        out[prefix + name] = field.default
        out.update(_nested(field.annotation, prefix + name))
    return out


def _rows() -> dict[str, list[str]]:
    rows = {}
    for line in SCHEMA_PAGE.read_text().splitlines():
        m = re.match(r"\| `([^`]+)` \|(.*)\|$", line)
        if m:
            rows[m.group(1)] = [c.strip() for c in m.group(2).split(" | ")]
    return rows


def _shown(value) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def test_problem_file_page_lists_every_key_with_its_default():
    rows = _rows()
    schema = _paths(PredictionDocument)
    missing = sorted(set(schema) - set(rows))
    assert not missing, f"docs/api/problem-files.md lacks {missing}"
    extra = sorted(set(rows) - set(schema))
    assert not extra, f"docs/api/problem-files.md documents keys the schema does not have: {extra}"
    staggered = {f.name: f.default for f in dataclasses.fields(Staggered)}
    for path, default in schema.items():
        cell = rows[path][1]  # type | default | meaning
        key = path.rsplit(".", 1)[-1]
        if path.startswith("coupling.") and default is None:
            default = staggered[key]  # the file leaves it to Staggered's own default
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            numbers = [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?", cell)]
            assert float(default) in numbers, (path, default, cell)
        elif isinstance(default, (str, bool)):
            assert _shown(default) in cell, (path, default, cell)
    intervals = rows["transcription.intervals"][1]
    assert str(HermiteSimpson().intervals) in intervals and str(BSpline().intervals) in intervals
    assert str(BSpline().control_points) in rows["transcription.control_points"][1]
