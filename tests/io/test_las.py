"""saropt.io.las: LAS 1.4 / LAZ round trips, CRS record, units (feet), missing CRS."""

from __future__ import annotations

import laspy
import numpy as np
import pyproj
import pytest

from saropt.errors import InputError
from saropt.io.las import metre_crs, read_points, write_points
from tests.conftest import shared_file

#: stored resolution is 1 mm, so a round trip is exact to half of it [m]
ROUND_TRIP_TOL_M = 0.0005 + 1e-9
#: autzen's published extent in feet (PROVENANCE.md: X 636001-637179, Z 406-521 ft)
AUTZEN_X_FT = (636001.0, 637179.0)
AUTZEN_Z_FT = (406.0, 521.0)
FOOT_M = 0.3048  # international foot [m]


def _cloud(n=500, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([
        691000 + rng.uniform(0, 300, n),
        5334000 + rng.uniform(0, 300, n),
        480 + rng.uniform(0, 60, n),
    ])


@pytest.mark.parametrize("ext", ["las", "laz"])
def test_round_trip_with_extra_dims(tmp_path, ext):
    xyz = _cloud()
    n = len(xyz)
    extra = {
        "sar_row": np.arange(n, dtype=np.int32),
        "sar_col": (np.arange(n) * 2).astype(np.int32),
        "cost": np.linspace(0, 1, n).astype(np.float32),
        "quality": np.linspace(-5, 5, n),
    }
    path = tmp_path / f"c.{ext}"
    write_points(path, xyz, epsg=32632, extra=extra)
    back, crs, ex = read_points(path)
    assert np.max(np.abs(back - xyz)) <= ROUND_TRIP_TOL_M
    assert crs.to_epsg() == 32632
    for k, v in extra.items():
        assert ex[k].dtype == v.dtype
        np.testing.assert_array_equal(ex[k], v)
    las = laspy.read(path)
    assert str(las.header.version) == "1.4"
    assert las.header.point_format.id == 6
    assert las.header.global_encoding.wkt
    wkt = [v for v in las.header.vlrs if v.record_id == 2112]
    assert len(wkt) == 1 and "UTM zone 32N" in wkt[0].string
    assert las.header.are_points_compressed == (ext == "laz")
    # nothing but the destination is left in the folder (atomic write)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_bad_inputs(tmp_path):
    xyz = _cloud(10)
    with pytest.raises(InputError, match="shape"):
        write_points(tmp_path / "a.las", xyz[:, :2], epsg=32632)
    bad = xyz.copy()
    bad[3, 2] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        write_points(tmp_path / "a.las", bad, epsg=32632)
    with pytest.raises(InputError, match="extension"):
        write_points(tmp_path / "a.xyz", xyz, epsg=32632)
    with pytest.raises(InputError, match="shape"):
        write_points(tmp_path / "a.las", xyz, epsg=32632, extra={"q": np.zeros(3)})
    with pytest.raises(InputError, match="standard LAS"):
        write_points(tmp_path / "a.las", xyz, epsg=32632, extra={"intensity": np.zeros(10)})
    with pytest.raises(InputError, match="epsg"):
        write_points(tmp_path / "a.las", xyz)
    with pytest.raises(InputError, match="not found"):
        read_points(tmp_path / "missing.laz")
    assert not (tmp_path / "a.las").exists()


def test_empty_cloud_round_trip(tmp_path):
    path = tmp_path / "e.laz"
    write_points(path, np.zeros((0, 3)), epsg=32633, extra={"cost": np.zeros(0, np.float32)})
    xyz, crs, ex = read_points(path)
    assert xyz.shape == (0, 3) and crs.to_epsg() == 32633 and ex["cost"].shape == (0,)


@pytest.mark.parametrize("name", ["autzen_trim.las", "autzen_trim.laz"])
def test_autzen_feet_converted_to_metres(name):
    path = shared_file("lidar", name)
    xyz_ft, crs_ft, _ = read_points(path, to_metres=False)
    xyz, crs, extra = read_points(path)
    assert len(xyz) == 110_000
    assert crs_ft.axis_info[0].unit_name == "foot"
    assert all(ax.unit_name == "metre" for ax in crs.axis_info)
    assert AUTZEN_X_FT[0] - 1 <= xyz_ft[:, 0].min() and xyz_ft[:, 0].max() <= AUTZEN_X_FT[1] + 1
    assert AUTZEN_Z_FT[0] - 1 <= xyz_ft[:, 2].min() and xyz_ft[:, 2].max() <= AUTZEN_Z_FT[1] + 1
    np.testing.assert_allclose(xyz, xyz_ft * FOOT_M, rtol=0, atol=1e-9)
    # the metre CRS puts every point at the same place on Earth as the foot CRS
    to_ll_ft = pyproj.Transformer.from_crs(crs_ft, 4326, always_xy=True)
    to_ll_m = pyproj.Transformer.from_crs(crs, 4326, always_xy=True)
    a = np.array(to_ll_ft.transform(xyz_ft[::997, 0], xyz_ft[::997, 1]))
    b = np.array(to_ll_m.transform(xyz[::997, 0], xyz[::997, 1]))
    np.testing.assert_allclose(a, b, atol=1e-9)  # degrees: 0.1 mm
    assert set(np.unique(extra["classification"])) == {1, 2}


def test_warsaw_empty_crs_needs_override():
    path = shared_file("lidar", "warsaw_small.las")
    with pytest.raises(InputError, match="crs="):
        read_points(path)
    xyz, crs, _ = read_points(path, crs=2180)
    assert crs.to_epsg() == 2180 and len(xyz) == 3000
    assert 84.0 < xyz[:, 2].min() and xyz[:, 2].max() < 105.0


def test_metre_crs_of_metric_crs_is_equivalent():
    utm = pyproj.CRS.from_epsg(32632)
    t = pyproj.Transformer.from_crs(utm, metre_crs(utm), always_xy=True)
    np.testing.assert_allclose(t.transform(691000.0, 5334000.0), (691000.0, 5334000.0), atol=1e-6)


#: LAS 1.4 R15 table 24: ExtraBytes data_type codes
EXTRA_BYTES_TYPE = {np.dtype("u1"): 1, np.dtype("i1"): 2, np.dtype("u2"): 3, np.dtype("i2"): 4,
                    np.dtype("u4"): 5, np.dtype("i4"): 6, np.dtype("u8"): 7, np.dtype("i8"): 8,
                    np.dtype("f4"): 9, np.dtype("f8"): 10}


@pytest.mark.parametrize("ext", ["las", "laz"])
def test_header_and_vlrs_follow_las14_byte_layout(tmp_path, ext):
    """Parse the written bytes by the specification, as PDAL's or CloudCompare's readers do."""
    import struct

    xyz = _cloud(100)
    extra = {"sar_row": np.arange(100, dtype=np.int32), "quality": np.ones(100, np.float32),
             "cost_id": np.full(100, 2, np.uint8)}
    path = tmp_path / f"c.{ext}"
    write_points(path, xyz, epsg=32632, extra=extra)
    raw = path.read_bytes()
    assert raw[:4] == b"LASF" and raw[24:26] == bytes([1, 4])
    (encoding,) = struct.unpack("<H", raw[6:8])
    assert encoding & 0x10  # bit 4: the CRS is WKT
    (header_size,) = struct.unpack("<H", raw[94:96])
    (n_vlr,) = struct.unpack("<I", raw[100:104])
    fmt = raw[104] & 0x3F  # LAZ sets the two high bits
    (rec_len,) = struct.unpack("<H", raw[105:107])
    assert header_size == 375 and fmt == 6 and rec_len == 30 + 4 + 4 + 1
    (n_points,) = struct.unpack("<Q", raw[247:255])
    assert n_points == 100
    pos, vlrs = header_size, {}
    for _ in range(n_vlr):
        user, rid, length = struct.unpack("<2x16sHH", raw[pos:pos + 22])
        vlrs[(user.rstrip(b"\0").decode(), rid)] = raw[pos + 54:pos + 54 + length]
        pos += 54 + length
    wkt = vlrs[("LASF_Projection", 2112)].rstrip(b"\0").decode()
    assert wkt.startswith("PROJCS[") and pyproj.CRS.from_wkt(wkt).to_epsg() == 32632
    eb = vlrs[("LASF_Spec", 4)]
    assert len(eb) == 192 * len(extra)
    for i, (name, arr) in enumerate(extra.items()):
        rec = eb[192 * i:192 * (i + 1)]
        assert rec[2] == EXTRA_BYTES_TYPE[arr.dtype]
        assert rec[4:36].rstrip(b"\0").decode() == name
    if ext == "laz":  # the reference LASzip library decodes what lazrs encoded
        if not laspy.LazBackend.Laszip.is_available():
            pytest.skip("laszip (LASzip bindings) not installed")
        a = laspy.read(path, laz_backend=laspy.LazBackend.Laszip)
        b = laspy.read(path, laz_backend=laspy.LazBackend.Lazrs)
        assert np.array_equal(a.points.array, b.points.array)
