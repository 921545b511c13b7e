"""Binary PLY for tools without LAS/LAZ (issue 17 item 3): the values round trip, the header
names the shift, and Debian's CloudCompare (skipped when absent) opens it and, with one
explicit -GLOBAL_SHIFT for both clouds, gives the C2C distances saropt computes."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.evaluation.api import knn_plane_distances
from saropt.io.ply import read_ply_header, write_ply

CLOUDCOMPARE = shutil.which("CloudCompare")
#: CloudCompare's float32 coordinates after the shift (a few hundred metres: ~3e-5 m) and
#: its exported 6 decimals: the medians agree to far below this [m]
C2C_MEDIAN_TOL_M = 1e-3
_NUMPY = {"double": "<f8", "float": "<f4", "uchar": "u1", "ushort": "<u2", "int": "<i4"}


def read_ply(path):
    """(header lines, structured array) of a binary little-endian PLY written here."""
    head = read_ply_header(path)
    props = [line.split()[1:] for line in head if line.startswith("property")]
    dt = np.dtype([(name, _NUMPY[t]) for t, name in props])
    size = len("\n".join(head)) + 1
    return head, np.fromfile(path, dtype=dt, offset=size)


def _city(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(0, 200, n), rng.uniform(0, 150, n)
    z = 520 + 0.02 * x + np.where((x > 50) & (x < 90) & (y > 40) & (y < 80), 15.0, 0.0)
    return np.column_stack([x + 690_123.4, y + 5_335_210.9, z])


def test_ply_round_trip_and_shift_comment(tmp_path):
    xyz = _city()
    fields = {"intensity": np.arange(len(xyz), dtype=np.uint16), "quality": np.ones(len(xyz), np.float32)}
    shift = write_ply(tmp_path / "c.ply", xyz, fields=fields, crs_name="WGS 84 / UTM zone 32N")
    assert shift == (-690_000.0, -5_335_000.0, 0.0)
    head, rec = read_ply(tmp_path / "c.ply")
    assert head[1] == "format binary_little_endian 1.0"
    assert any(line.startswith("comment global_shift -690000.000 -5335000.000 0.000") for line in head)
    np.testing.assert_array_equal(np.column_stack([rec["x"], rec["y"], rec["z"]]), xyz)
    np.testing.assert_array_equal(rec["intensity"], fields["intensity"])
    with pytest.raises(InputError, match="identifier"):
        write_ply(tmp_path / "bad.ply", xyz, fields={"x": fields["quality"]})


def cloudcompare_c2c_median(folder, compared, reference, shift, k=6) -> float:
    """CloudCompare's median C2C distance (local LS model of k neighbours) between two PLY
    files opened with one explicit global shift (the README's recipe)."""
    gs = [f"{v:.3f}" for v in shift]
    cmd = [CLOUDCOMPARE, "-SILENT", "-NO_TIMESTAMP", "-AUTO_SAVE", "OFF", "-C_EXPORT_FMT", "ASC",
           "-PREC", "6", "-O", "-GLOBAL_SHIFT", *gs, str(compared), "-O", "-GLOBAL_SHIFT", *gs,
           str(reference), "-C2C_DIST", "-MODEL", "LS", "KNN", str(k), "-SAVE_CLOUDS"]
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    subprocess.run(cmd, cwd=folder, env=env, check=True, capture_output=True, timeout=300)
    out = np.loadtxt(folder / f"{compared.stem}_C2C_DIST.asc")
    return float(np.median(out[:, -1]))


@pytest.mark.skipif(CLOUDCOMPARE is None, reason="CloudCompare not installed (Debian package cloudcompare)")
def test_cloudcompare_opens_the_ply_and_agrees(tmp_path):
    ref = _city(seed=1)
    rng = np.random.default_rng(2)
    q = ref[rng.integers(0, len(ref), 500)] + rng.normal(0, 0.5, (500, 3))
    shift = write_ply(tmp_path / "points.ply", q, fields={"intensity": np.full(500, 7, np.uint16)})
    write_ply(tmp_path / "lidar.ply", ref, shift=shift)
    cc = cloudcompare_c2c_median(tmp_path, tmp_path / "points.ply", tmp_path / "lidar.ply", shift)
    ours = float(np.median(knn_plane_distances(q, ref, cloudcompare=True).distance))
    assert cc == pytest.approx(ours, abs=C2C_MEDIAN_TOL_M)
