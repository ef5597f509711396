"""Marker files: .trc and C3D round trips, units, dropped-out markers, and one clear error per bad file."""

from __future__ import annotations

import numpy as np
import pytest

from equipoise.errors import MotionFileError
from equipoise.results.markers import MarkerData, read_c3d, read_markers, read_trc, write_c3d, write_trc


def _markers(n=12, rate=100.0):
    rng = np.random.default_rng(3)
    t = np.arange(n) / rate
    pos = rng.uniform(-1.5, 1.5, (n, 3, 3))
    pos[4:7, 1] = np.nan  # 'elbow' dropped out for three frames
    return MarkerData(t, ("shoulder", "elbow", "wrist"), pos, rate)


def test_trc_round_trip_in_metres_is_exact(tmp_path):
    mk = _markers()
    back = read_trc(write_trc(mk, tmp_path / "m.trc"))
    assert back.names == mk.names and back.rate == mk.rate
    assert np.array_equal(back.time, mk.time)
    assert np.array_equal(back.positions, mk.positions, equal_nan=True)
    assert not back.visible()[4:7, 1].any() and back.visible()[:4].all()


@pytest.mark.parametrize("units", ["mm", "cm"])
def test_trc_in_mm_and_cm_reads_back_in_metres(tmp_path, units):
    mk = _markers()
    text = write_trc(mk, tmp_path / "m.trc", units=units).read_text()
    assert text.splitlines()[2].split("\t")[4] == units
    back = read_markers(tmp_path / "m.trc")
    np.testing.assert_allclose(back.positions, mk.positions, rtol=1e-15, atol=1e-16)
    assert np.array_equal(np.isnan(back.positions), np.isnan(mk.positions))


def test_trc_layout(tmp_path):
    lines = write_trc(_markers(n=3), tmp_path / "m.trc").read_text().splitlines()
    assert lines[0].split("\t")[:3] == ["PathFileType", "4", "(X/Y/Z)"]
    assert lines[1].split("\t") == ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
                                    "OrigDataStartFrame", "OrigNumFrames"]
    assert lines[2].split("\t") == ["100.0", "100.0", "3", "3", "m", "100.0", "1", "3"]
    assert lines[3].split("\t") == ["Frame#", "Time", "shoulder", "", "", "elbow", "", "", "wrist"]
    assert lines[4].split("\t")[2:5] == ["X1", "Y1", "Z1"] and lines[4].split("\t")[-1] == "Z3"
    assert lines[6].split("\t")[:2] == ["1", "0.0"]


def test_trc_rows_that_stop_early_and_nan_cells_are_dropouts(tmp_path):
    p = tmp_path / "short.trc"
    p.write_text("PathFileType\t4\t(X/Y/Z)\tshort.trc\n"
                 "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
                 "50\t50\t2\t2\tmm\t50\t1\t2\nFrame#\tTime\ta\t\t\tb\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
                 "1\t0\t1\t2\t3\n2\t0.02\tNaN\tNaN\tNaN\t4\t5\t6\n")
    mk = read_trc(p)
    assert np.isnan(mk.positions[0, 1]).all() and np.isnan(mk.positions[1, 0]).all()
    np.testing.assert_allclose(mk.positions[0, 0], [1e-3, 2e-3, 3e-3])
    np.testing.assert_allclose(mk.positions[1, 1], [4e-3, 5e-3, 6e-3])


@pytest.mark.parametrize("edit, match", [
    (lambda L: ["Hello"] + L[1:], r"m.trc:1: not a .trc file"),
    (lambda L: L[:2] + [L[2].replace("\tm\t", "\tinch\t")] + L[3:], r"m.trc:3: Units must be"),
    (lambda L: L[:-1], r"NumFrames=12 but the file has 11 rows \(truncated\?\)"),
    (lambda L: L[:8] + [L[8].replace(L[8].split("\t")[3], "1.0x", 1)] + L[9:], r"m.trc:9: shoulder.Y is not a number"),
    (lambda L: L[:3] + [L[3].replace("wrist", "")] + L[4:], r"m.trc:4: 2 marker names for NumMarkers=3"),
    (lambda L: L[:9] + [L[9].replace(L[9].split("\t")[1], "0.0", 1)] + L[10:], r"m.trc.*time must be finite and increasing"),
])
def test_bad_trc_is_one_clear_error(tmp_path, edit, match):
    p = write_trc(_markers(), tmp_path / "m.trc")
    p.write_text("\n".join(edit(p.read_text().splitlines())) + "\n")
    with pytest.raises(MotionFileError, match=match):
        read_trc(p)


def test_c3d_round_trip_to_float32(tmp_path, request):
    request.getfixturevalue("ezc3d")
    mk = _markers()
    back = read_c3d(write_c3d(mk, tmp_path / "m.c3d"))
    assert back.names == mk.names and back.rate == mk.rate
    np.testing.assert_allclose(back.time, mk.time, rtol=0, atol=1e-15)
    assert np.array_equal(np.isnan(back.positions), np.isnan(mk.positions))
    # C3D stores 32-bit floats of millimetres: 2^-24 relative, 1.5 m -> 0.1 µm
    np.testing.assert_allclose(back.positions, mk.positions, rtol=2**-23, atol=0)


def test_bad_c3d_and_suffix(tmp_path, request):
    request.getfixturevalue("ezc3d")
    p = tmp_path / "junk.c3d"
    p.write_bytes(b"not a c3d file at all" * 10)
    with pytest.raises(MotionFileError, match="junk.c3d"):
        read_c3d(p)
    with pytest.raises(MotionFileError, match="missing.c3d: no such file"):
        read_c3d(tmp_path / "missing.c3d")
    with pytest.raises(MotionFileError, match=r"m.csv: marker files are .trc or .c3d"):
        read_markers(tmp_path / "m.csv")


def test_marker_data_checks():
    with pytest.raises(MotionFileError, match="shape"):
        MarkerData(np.arange(3.0), ("a",), np.zeros((3, 2, 3)), 1.0)
    with pytest.raises(MotionFileError, match="unique"):
        MarkerData(np.arange(3.0), ("a", "a"), np.zeros((3, 2, 3)), 1.0)
    with pytest.raises(MotionFileError, match="rate"):
        MarkerData(np.arange(3.0), ("a",), np.zeros((3, 1, 3)), 0.0)
