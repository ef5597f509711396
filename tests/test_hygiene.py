"""Source hygiene that review would otherwise have to catch: backends and issue references.

* The library never sets a matplotlib backend or goes through ``pyplot`` (figures use the object
  API, so a user's chosen backend is left alone; the behaviour itself is tested in a fresh
  interpreter in tests/results/test_results_plots.py).
* Comments, docstrings and docs do not cite this project's issue numbers: they say why, not where
  the request came from (another project's tracker, as ``casadi#2293``, may be cited in docs).
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = [p for d in ("src", "tests", "benchmarks") for p in (ROOT / d).rglob("*.py") if p != Path(__file__).resolve()]
DOCS = list((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]

# "#12" after a space or at a line's start; not a colour ("#1f77b4", color:#222) nor another tracker (casadi#2293)
NUMBER = r"(?<![\w/&:\"'])#\d+\b(?![0-9a-fA-F])"
OUR_ISSUE = re.compile(r"\b[Ii]ssues?\b|" + NUMBER)
DOC_ISSUE = re.compile(r"\b[Ii]ssues?\s+#?\d|\b[Tt]he issue\b|" + NUMBER)


def _hits(paths, pattern):
    out = []
    for p in paths:
        for k, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line):
                out.append(f"{p.relative_to(ROOT)}:{k}: {line.strip()}")
    return out


def test_the_library_never_sets_a_matplotlib_backend():
    lib = [p for p in (ROOT / "src").rglob("*.py")]
    assert not _hits(lib, re.compile(r"matplotlib\.use\(|import matplotlib\.pyplot|from matplotlib import pyplot"))


def test_no_issue_numbers_in_code_or_docs():
    assert not _hits(CODE, OUR_ISSUE)
    assert not _hits([p for p in DOCS if p.exists()], DOC_ISSUE)
