"""Round trips of every result format, an independent reader of OpenSim's format, atomic writes.

"Exact" means bit-identical IEEE doubles (compared as uint64 bit patterns, so
that -0.0 and 0.0 differ), except where a ``.mot`` converts radians to
degrees: there the degree values in the file are exact and the radians come
back within one unit in the last place (see ``equipoise.results.opensim``).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from equipoise.results import Trajectory
from equipoise.results.atomic import atomic_output, atomic_write_text
from equipoise.results.trajectory import package_versions

from results_runs import short_run

# awkward doubles: signed zero, subnormals, extremes, values with 17 significant digits
AWKWARD = np.array([0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308, math.pi, -1 / 3,
                    0.1 + 0.2, 1e-17, 123456789.12345679, 2.0 ** -1074 * 3, -9.999999999999999e22])


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, np.float64)).view(np.uint64)


def assert_bit_equal(a, b):
    np.testing.assert_array_equal(bits(a), bits(b))


def awkward_trajectory() -> Trajectory:
    n = AWKWARD.size
    cols = {"theta1": AWKWARD, "theta1_dot": AWKWARD[::-1].copy(), "smd.r": np.linspace(-1, 1, n) / 3,
            "smd.Fx": AWKWARD * 0.5}
    units = {"theta1": "rad", "theta1_dot": "rad/s", "smd.r": "m", "smd.Fx": "N"}
    meta = {"model": "awkward", "coordinates": ["theta1", "smd.r"], "options": {"dt": 0.1, "tuple": (1, 2)},
            "solver": {"method": "none", "steps": 3}, "note": "N·m, θ, ünïcode"}
    return Trajectory(np.arange(n) * 0.1, cols, units, meta, status="diverged")


def assert_same(a: Trajectory, b: Trajectory, *, meta: bool = True):
    assert b.names == a.names
    assert_bit_equal(b.time, a.time)
    for n in a.names:
        assert_bit_equal(b[n], a[n])
    if meta:
        assert b.units == a.units
        assert b.meta == a.meta
        assert b.status == a.status


def test_meta_is_json_data_and_versions_are_stamped():
    tr = awkward_trajectory()
    assert tr.meta["options"]["tuple"] == [1, 2]  # normalised through JSON
    v = tr.versions
    assert set(v) == {"equipoise", "casadi", "numpy", "python"}
    import casadi

    assert v["casadi"] == casadi.__version__ and v["numpy"] == np.__version__
    assert package_versions() == v
    given = Trajectory([0.0], {}, meta={"versions": {"equipoise": "0.0.1"}})
    assert given.versions == {"equipoise": "0.0.1"}  # a producer's (or a file's) versions are kept
    assert not tr.ok and tr.solver_stats == {"method": "none", "steps": 3}


def test_csv_round_trip_is_bit_exact(tmp_path):
    for tr in (awkward_trajectory(), short_run("two-link-smd")[1]):
        p = tr.to_csv(tmp_path / "t.csv")
        back = Trajectory.from_csv(p, units=tr.units, meta=tr.meta, status=tr.status)
        assert_same(tr, back)
    bare = Trajectory.from_csv(p)
    assert bare.meta["versions"] is None  # a CSV alone does not say who wrote it


def test_csv_rejects_ragged_rows(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("time,a\n0.0,1.0\n0.1\n")
    with pytest.raises(ValueError, match="rows"):
        Trajectory.from_csv(p)


@pytest.mark.parametrize("suffix", [".h5", ".sto"])
def test_lossless_formats_round_trip_exactly(tmp_path, suffix):
    for tr in (awkward_trajectory(), short_run("two-link-smd")[1]):
        p = tr.save(tmp_path / f"t{suffix}")
        assert_same(tr, Trajectory.load(p))


def test_hdf5_layout_is_readable_without_equipoise(tmp_path):
    import h5py

    tr = short_run("one-link-smd")[1]
    with h5py.File(tr.save(tmp_path / "t.h5"), "r") as f:
        assert list(f["columns"]) == tr.names  # creation order kept
        assert f["columns/smd.Fx"].attrs["unit"] == "N"
        assert json.loads(f.attrs["meta"])["model"] == tr.meta["model"]
        assert_bit_equal(f["time"][()], tr.time)


def test_mot_in_degrees_round_trips_to_one_ulp(tmp_path):
    tr = awkward_trajectory()
    small = (np.abs(AWKWARD) < 1e306) & (np.abs(AWKWARD[::-1]) < 1e306)  # in degrees they would overflow
    tr = Trajectory(tr.time[small], {n: v[small] for n, v in tr.columns.items()}, tr.units, tr.meta, tr.status)
    back = Trajectory.load(tr.save(tmp_path / "t.mot"))  # .mot: inDegrees=yes by default
    assert back.units == tr.units and back.meta == tr.meta and back.status == tr.status
    for n in ("smd.r", "smd.Fx"):  # not angles: never converted, bit-exact
        assert_bit_equal(back[n], tr[n])
    for n in ("theta1", "theta1_dot"):
        x, y = tr[n], back[n]
        # two roundings (x*(180/pi), then /(180/pi)): |y - x| <= 2^-52 |x| <= one ulp of x
        assert np.all(np.abs(y - x) <= np.spacing(np.abs(x))), n
    # the same bound on 200 000 values, and most come back bit-identical (about 91 %)
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-10, 10, 100_000), 10.0 ** rng.uniform(-300, 300, 100_000)])
    t = np.arange(x.size, dtype=float)
    big = Trajectory(t, {"q": x}, {"q": "rad"})
    y = Trajectory.load(big.save(tmp_path / "big.mot"))["q"]
    assert np.all(np.abs(y - x) <= np.spacing(np.abs(x)))
    assert np.mean(y == x) > 0.85


def test_sto_refuses_what_opensim_cannot_read(tmp_path):
    with pytest.raises(ValueError, match="whitespace"):
        Trajectory([0.0, 1.0], {"a b": [1.0, 2.0]}).save(tmp_path / "x.sto")
    with pytest.raises(ValueError, match="non-finite"):
        Trajectory([0.0, 1.0], {"a": [1.0, np.nan]}).save(tmp_path / "x.sto")
    with pytest.raises(ValueError, match="unknown result format"):
        Trajectory([0.0], {}).save(tmp_path / "x.xlsx")


# -- an independent reader, written from OpenSim's documentation ------------------------------
# "Storage (.sto) Files" / "Motion (.mot) Files" (OpenSim documentation): the first line is the
# name; nRows= the number of data rows; nColumns= the number of columns *including time*; since
# 2.3.2 also version=1 and inDegrees=yes/no; the header ends with a line "endheader"; then a line of
# tab-separated column labels starting with time, then one row of tab-separated numbers per time.

def opensim_doc_reader(path):
    lines = open(path).read().split("\n")
    name = lines[0]
    header = {}
    i = 1
    while lines[i].strip() != "endheader":
        if "=" in lines[i]:
            k, v = lines[i].split("=", 1)
            header[k] = v
        i += 1
    labels = lines[i + 1].split("\t")
    rows = [ln.split("\t") for ln in lines[i + 2:] if ln]
    assert labels[0] == "time"
    assert int(header["nRows"]) == len(rows)
    assert int(header["nColumns"]) == len(labels)
    assert all(len(r) == len(labels) for r in rows)
    data = np.array(rows, dtype=float)
    return name, header, labels, data


def test_mot_of_joint_angles_reads_with_an_independent_parser(tmp_path):
    case, tr = short_run("two-link-smd")
    coords = tr.meta["coordinates"]
    p = tr.save(tmp_path / "coordinates.mot", columns=coords)
    name, header, labels, data = opensim_doc_reader(p)
    assert name == tr.meta["model"]
    assert header["version"] == "1" and header["inDegrees"] == "yes"
    assert labels == ["time", *coords]
    assert_bit_equal(data[:, 0], tr.time)
    for j, c in enumerate(coords, start=1):
        if tr.units[c] == "rad":  # revolute: written in degrees, exactly x * (180/pi)
            assert_bit_equal(data[:, j], tr[c] * (180.0 / math.pi))
            np.testing.assert_allclose(np.deg2rad(data[:, j]), tr[c], rtol=4.5e-16, atol=0)
        else:  # prismatic (smd.r, m): as it is
            assert_bit_equal(data[:, j], tr[c])


def test_sto_in_radians_reads_with_an_independent_parser(tmp_path):
    tr = short_run("one-link-smd")[1]
    name, header, labels, data = opensim_doc_reader(tr.save(tmp_path / "t.sto"))
    assert header["inDegrees"] == "no"
    assert labels[1:] == tr.names
    for j, n in enumerate(tr.names, start=1):
        assert_bit_equal(data[:, j], tr[n])


def test_foreign_sto_converts_only_named_angles(tmp_path):
    p = tmp_path / "foreign.mot"
    p.write_text("Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\n\nUnits are S.I.\nendheader\n"
                 "time\tknee_angle\tpelvis_tx\n0\t90\t0.5\n0.01\t45\t0.25\n")
    tr = Trajectory.load(p, angles=["knee_angle"])
    np.testing.assert_allclose(tr["knee_angle"], [math.pi / 2, math.pi / 4], rtol=1e-15)
    assert tr.units["knee_angle"] == "rad" and tr["pelvis_tx"].tolist() == [0.5, 0.25]
    assert tr.meta["opensim_header"]["name"] == "Coordinates" and tr.meta["versions"] is None
    bad = tmp_path / "bad.sto"
    bad.write_text("x\nnRows=3\nnColumns=2\nendheader\ntime\ta\n0\t1\n")
    with pytest.raises(ValueError, match="nRows=3"):
        Trajectory.load(bad)


# -- atomic writes ---------------------------------------------------------------------------

def test_interrupted_write_leaves_the_old_file_and_no_debris(tmp_path, monkeypatch):
    target = tmp_path / "trajectory.h5"
    tr = short_run("one-link")[1]
    tr.save(target)
    before = target.read_bytes()
    import h5py

    real = h5py.Group.create_dataset
    calls = {"n": 0}

    def failing(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt("interrupted mid-file")
        return real(self, *a, **k)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(KeyboardInterrupt):
        short_run("one-link-smd")[1].save(target)
    assert target.read_bytes() == before
    assert os.listdir(tmp_path) == ["trajectory.h5"]


def test_atomic_output_publishes_only_complete_files(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "old")
    with pytest.raises(RuntimeError):
        with atomic_output(p) as tmp:
            tmp.write_text("half")
            assert p.read_text() == "old"  # not visible before the rename
            raise RuntimeError("crash")
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["a.txt"]


def test_a_run_that_cannot_be_written_whole_writes_nothing(tmp_path):
    """Column labels OpenSim cannot hold are refused before any file of the run folder is written
    (it used to leave trajectory.csv and .h5 behind, then fail on .sto)."""
    from equipoise.report.rundir import write_run

    t = np.linspace(0.0, 1.0, 5)
    traj = Trajectory(t, {"my smd.r": t}, {"my smd.r": "m"})
    with pytest.raises(ValueError, match="whitespace"):
        write_run(traj, tmp_path / "run", animation=False)
    assert not (tmp_path / "run").exists()


def test_atomic_write_many_is_all_complete_or_nothing_renamed(tmp_path, monkeypatch):
    from equipoise.results import atomic

    files = [(tmp_path / f"r{i}.json", f'{{"i": {i}}}\n'.encode()) for i in range(5)]
    atomic.atomic_write_many(files)
    assert [p.read_bytes() for p, _ in files] == [d for _, d in files]
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind

    def fail():
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "sync", fail)  # the flush fails after every temporary file is written
    fresh = [(tmp_path / "new" / f"n{i}.json", b"{}\n") for i in range(3)]
    with pytest.raises(OSError, match="disk full"):
        atomic.atomic_write_many(fresh)
    assert not [p for p in (tmp_path / "new").iterdir()]  # neither a final name nor a temporary file
