"""The compile cache under a careless or hostile environment: unsafe parents, a read-only file system,
a compiler that does not exist, no compiler at all (the VM, announced once)."""

from __future__ import annotations

import errno
import logging
import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from typer.testing import CliRunner

from equipoise.cli import app
from equipoise.codegen import cache as codegen
from equipoise.codegen.fastmap import make_map
from equipoise.codegen.fastrun import make_run
from equipoise.errors import CacheSecurityError, CompilationError

needs_cc = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler on this machine")
runner = CliRunner()
_FIND = codegen.find_compiler  # the lru_cache'd function (some tests replace the module attribute)


def _step() -> ca.Function:
    x, u, h = ca.SX.sym("x", 2), ca.SX.sym("u", 2), ca.SX.sym("h")
    return ca.Function("hostile_step", [x, u, h], [x + h * ca.vertcat(x[1], -x[0] + u[0])])


@pytest.fixture(autouse=True)
def _fresh(monkeypatch):
    _FIND.cache_clear()
    monkeypatch.setattr(codegen, "_fallback_logged", set())
    yield
    _FIND.cache_clear()


def test_world_writable_parent_is_refused(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)  # writable by all, not sticky: anyone can rename our cache away
    with pytest.raises(CacheSecurityError, match="shared.*writable by others"):
        codegen.ensure_private_dir(shared / "kernels")


def test_sticky_world_writable_parent_is_accepted(tmp_path):
    shared = tmp_path / "tmpdir"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    assert codegen.ensure_private_dir(shared / "kernels").is_dir()


@pytest.mark.skipif(os.getuid() != 0, reason="making a folder of another user needs root")
def test_parent_owned_by_another_user_is_refused(tmp_path):
    other = tmp_path / "other"
    other.mkdir(mode=0o755)
    (other / "kernels").mkdir(mode=0o700)
    os.chown(other, 12345, 12345)
    with pytest.raises(CacheSecurityError, match="owned by uid 12345"):
        codegen.ensure_private_dir(other / "kernels")


def test_compiler_named_but_missing_is_refused(monkeypatch):
    monkeypatch.setenv("EQUIPOISE_CC", "/no/such/cc")
    with pytest.raises(CompilationError, match="/no/such/cc"):
        codegen.find_compiler()


@needs_cc
def test_read_only_cache_falls_back_to_the_vm_with_one_line(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(tmp_path / "ro" / "kernels"))

    def read_only(self, *a, **k):
        raise OSError(errno.EROFS, "Read-only file system", str(self))

    monkeypatch.setattr(Path, "mkdir", read_only)
    f = _step()
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen.cache"):
        run = make_run(f)
        mp = make_map(f)
        g = codegen.compiled(f)
    assert not run.compiled and not mp.compiled and g is f
    x = run(np.array([1.0, 0.0]), np.zeros(2), 0.01, 5)
    assert x.shape == (2, 5) and np.all(np.isfinite(x))
    lines = [r.message for r in caplog.records if "virtual machine" in r.message]
    assert len(lines) == 1 and "cannot be written" in lines[0]


def test_make_run_and_make_map_announce_the_vm_fallback(monkeypatch, caplog):
    monkeypatch.setattr(codegen, "find_compiler", lambda name=None: None)
    import equipoise.codegen.fastmap as fm
    import equipoise.codegen.fastrun as fr

    monkeypatch.setattr(fr, "find_compiler", lambda name=None: None)
    monkeypatch.setattr(fm, "find_compiler", lambda name=None: None)
    with caplog.at_level(logging.WARNING, logger="equipoise.codegen.cache"):
        assert not make_run(_step()).compiled
        assert not make_map(_step()).compiled
        assert not make_run(_step(), compile=False).compiled
    assert sum("virtual machine" in r.message for r in caplog.records) == 1


@pytest.mark.parametrize("env", [{"EQUIPOISE_CC": "/bin/false"}, {"EQUIPOISE_CC": "/no/such/cc"}, "insecure"])
def test_cache_and_compiler_failures_exit_1_with_one_message(tmp_path, monkeypatch, env):
    if env == "insecure":
        d = tmp_path / "open"
        d.mkdir()
        os.chmod(d, 0o777)
        monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(d))
    else:
        if env["EQUIPOISE_CC"] == "/bin/false" and not os.path.exists("/bin/false"):
            pytest.skip("no /bin/false")
        monkeypatch.setenv("EQUIPOISE_CACHE_DIR", str(tmp_path / "k"))
        for k, v in env.items():
            monkeypatch.setenv(k, v)
    r = runner.invoke(app, ["simulate", "one-link", "--method", "rk4", "--t-end", "0.01", "--no-animation",
                            "--out", str(tmp_path / "out")])
    assert r.exit_code == 1, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert "run failed" in r.output
