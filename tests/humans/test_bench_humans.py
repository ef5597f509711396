"""Smoke test of benchmark 6 (human trees): a quick run, a well-formed table, agreement with Pinocchio.

No timing is asserted (benchmarks report speed); the Pinocchio C++ loop is used only if cached.
"""

import json

import pytest

from equipoise.codegen.cache import find_compiler

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler: the benchmark measures compiled code")


def test_humans_quick():
    pytest.importorskip("pinocchio")
    from equipoise.bench import humans

    t = humans.run(quick=True, build_peer=False)
    col = {c: i for i, c in enumerate(t.columns)}
    assert len(t.rows) == 2 and all(len(r) == len(t.columns) for r in t.rows)
    json.dumps(t.as_dict(), allow_nan=False)
    for r in t.rows:
        assert r[col["model"]] == "de Leva sagittal + backpack" and r[col["nv"]] == 10
        assert r[col["max rel. diff"]] <= 1e-12
        assert r[col["instructions"]] > 0
    assert any("build target" in n for n in t.notes)
