"""Examples are tests: every Python block in README.md and every script in examples/ runs."""

import re
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _readme_blocks():
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.parametrize("code", _readme_blocks(), ids=lambda c: c.splitlines()[0][:40])
def test_readme_python_blocks_run(code):
    exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})


def test_readme_has_python_example():
    assert _readme_blocks(), "README.md must show a Python example"


def test_readme_starts_with_the_two_commands():
    head = (ROOT / "README.md").read_text().split("```")[1].split()
    assert head == ["make", "demo", "make", "test"]


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_example_scripts_run(script, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [str(script)])
    runpy.run_path(str(script), run_name="__main__")
