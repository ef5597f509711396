"""Hostile and careless scenario and problem files: one clear error each, never a traceback or a blow-up.

Each test here failed before the fix it guards: an alias bomb that ate memory, deep nesting that
raised RecursionError, ``type:`` given as a list or map, numbers whose squares overflow, a step so
small that ``round(t_end / dt)`` overflowed.  The seeded fuzz test at the end is the short form of
``scripts/fuzz.py``.
"""

from __future__ import annotations

import importlib.util
import resource
import sys
import time
from pathlib import Path

import pytest
import yaml

from equipoise.errors import InvalidModelError, InvalidProblemError
from equipoise.scenario.loader import load_scenario
from equipoise.scenario.yamlread import MAX_NODES, expanded_size

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "scenarios" / "two_link_smd.yaml"
BOMB = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 9))


def _write(tmp_path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _refused(path, *fragments, error=InvalidModelError):
    with pytest.raises(error) as exc:
        load_scenario(path)
    text = str(exc.value)
    assert str(path) in text
    for f in fragments:
        assert f in text, text
    return text


def test_alias_bomb_is_refused_quickly_naming_the_file(tmp_path):
    p = _write(tmp_path, BOMB + "model: *a8\nhorizon: {t_end: 1}\n")
    t0 = time.process_time()
    _refused(p, f"{MAX_NODES:,} nodes", "aliases")
    assert time.process_time() - t0 < 5.0  # before the fix: 3 GB and counting after a minute


def test_alias_bomb_in_a_prediction_file_is_refused(tmp_path):
    from equipoise.prediction.spec import load_prediction

    p = _write(tmp_path, BOMB + "name: x\nsystem: {case: two-link-smd}\nhorizon: 1\nobjectives: *a8\n", "p.yaml")
    with pytest.raises(InvalidProblemError, match="nodes"):
        load_prediction(p)


def test_expanded_size_counts_each_alias_as_its_subtree_and_visits_each_node_once():
    root = yaml.compose("a: &a [1, 2, 3]\nb: [*a, *a]\n", Loader=yaml.SafeLoader)
    # mapping 1 + keys a, b 2 + seq a (1 + 3) + seq b (1 + 2 * 4)
    assert expanded_size(root) == 1 + 2 + 4 + 9


def test_a_shared_anchor_still_loads_and_reports_duplicate_keys_once(tmp_path):
    text = EXAMPLE.read_text().replace("horizon:", "spare: &h {t_end: 3.0, t_end: 2.0}\nother: *h\nhorizon:", 1)
    msg = _refused(_write(tmp_path, text), "duplicate key 't_end'")
    assert msg.count("duplicate key") == 1


@pytest.mark.parametrize("depth", [200, 1000, 50_000])
def test_deep_nesting_is_one_error_not_a_recursion_error(tmp_path, depth):
    p = _write(tmp_path, "model: " + "[" * depth + "]" * depth + "\nhorizon: {t_end: 1}\n")
    _refused(p, "nested more than")


@pytest.mark.parametrize("kind", ["[pendulum]", "{a: 1}", "!!set {a: null}"])
def test_equipment_type_that_is_not_a_string(tmp_path, kind):
    text = EXAMPLE.read_text().replace("type: spring-mass-damper", f"type: {kind}")
    _refused(_write(tmp_path, text), "equipment[0]")


@pytest.mark.parametrize("old,new,key", [
    ("lengths: [1.2, 0.9]", "lengths: [1e200, 0.9]", "lengths[0]"),
    ("theta1: -0.7853981633974483", "theta1: 1.0e+300", "theta1"),
    ("theta1: -0.7853981633974483", "theta1: -1.0e+308", "theta1"),
    ("mass: 0.2 ", f"mass: {10 ** 400} ", "equipment[0].mass"),
])
def test_implausible_magnitudes_are_refused_with_the_key(tmp_path, old, new, key):
    text = EXAMPLE.read_text()
    assert old in text
    _refused(_write(tmp_path, text.replace(old, new)), key, "implausible magnitude")


@pytest.mark.parametrize("dt", ["1e-320", "5e-324", "1.0e-13"])
def test_a_step_too_small_to_count_is_refused(tmp_path, dt):
    text = EXAMPLE.read_text().replace("dt: 0.001", f"dt: {dt}")
    _refused(_write(tmp_path, text), "horizon.dt", "too many")


def test_binary_file_error_names_the_file(tmp_path):
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\xff\xfe\x00\x01model: 1")
    _refused(p, "UTF-8")


# --- the seeded fuzz campaign, short ------------------------------------------------------------------
def _fuzz():
    spec = importlib.util.spec_from_file_location("equipoise_fuzz", ROOT / "scripts" / "fuzz.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _mapped_bytes() -> int:
    """This process's virtual size (Linux /proc; elsewhere a fixed 1 GiB)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 2**30


def test_fuzzed_examples_load_or_are_refused_never_crash(tmp_path):
    fuzz = _fuzz()
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    # 2 GiB above what this process already maps: in a full run it holds every library the suite loaded
    # (and thread stacks), so a fixed cap would starve the harness itself rather than catch a blow-up
    limit = _mapped_bytes() + 2 * 2**30
    if soft == resource.RLIM_INFINITY or soft > limit:  # a blow-up becomes MemoryError, counted as a crash
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        stats = fuzz.run_loader_cases(fuzz.mutated_cases(250, seed=12), per_case_s=10.0, folder=tmp_path)
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    assert stats["crashes"] == [] and stats["hangs"] == []
    assert stats["ok"] > 10 and stats["refused"] > 100  # the mutations both keep and break files
    assert sys.getrecursionlimit() <= 10_000


@pytest.mark.parametrize("target", ["/dev/zero", "folder", "big"])
def test_devices_folders_and_huge_files_are_refused_without_reading_them_whole(tmp_path, target):
    if target == "/dev/zero" and not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    path = Path(target) if target.startswith("/") else tmp_path / target
    if target == "folder":
        path.mkdir()
    elif target == "big":
        path.write_text("# padding\n" * 2_000_000)
    with pytest.raises(InvalidModelError) as exc:
        load_scenario(path)
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("text", ["spring-mass-damper: null\n", "pendulum: 1\nmodel: {}\nhorizon: {t_end: 1}\n"])
def test_a_top_level_key_named_like_an_equipment_type(tmp_path, text):
    _refused(_write(tmp_path, text), "unknown key")
