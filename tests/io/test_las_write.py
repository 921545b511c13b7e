"""The chunked LAS / LAZ writer (issue 8): the file open_point_writer writes chunk by chunk
is byte for byte the one write_points writes at once; bad chunks fail without leaving a
file; read_point_chunks(with_extra=True) gives read_points' arrays."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.io.las import open_point_writer, read_point_chunks, read_points, write_points

#: points of the test cloud: more than one LAZ chunk (laspy / LASzip: 50 000 points)
N_POINTS = 120_017


def _cloud(n=N_POINTS, seed=0):
    rng = np.random.default_rng(seed)
    xyz = np.column_stack([691_000.3 + rng.uniform(0, 900, n), 5_335_000.7 + rng.uniform(0, 700, n),
                           500 + rng.normal(0, 5, n)])
    extra = {"sar_row": rng.integers(0, 1000, n).astype(np.int32),
             "sar_col": rng.integers(0, 1500, n).astype(np.int32),
             "cost_id": rng.integers(1, 4, n).astype(np.uint8),
             "quality": rng.random(n).astype(np.float32),
             "weight": rng.normal(size=n)}  # float64
    return xyz, extra


def _chunked(path, xyz, extra, chunk, **kw):
    with open_point_writer(path, mins=xyz.min(axis=0) if len(xyz) else None,
                           maxs=xyz.max(axis=0) if len(xyz) else None,
                           extra_types={k: v.dtype for k, v in extra.items()}, **kw) as w:
        for s in range(0, len(xyz), chunk):
            w.write(xyz[s:s + chunk], {k: v[s:s + chunk] for k, v in extra.items()})
    return w


@pytest.mark.parametrize("ext", [".laz", ".las"])
@pytest.mark.parametrize("chunk", [999, 50_000, 77_777, 10**6])
def test_chunked_file_equals_write_points_byte_for_byte(tmp_path, ext, chunk):
    xyz, extra = _cloud()
    write_points(tmp_path / f"one{ext}", xyz, epsg=32632, extra=extra)
    w = _chunked(tmp_path / f"chunks{ext}", xyz, extra, chunk, epsg=32632)
    assert w.count == N_POINTS
    assert (tmp_path / f"chunks{ext}").read_bytes() == (tmp_path / f"one{ext}").read_bytes()
    back, _, got = read_points(tmp_path / f"chunks{ext}")
    np.testing.assert_allclose(back, xyz, rtol=0, atol=0.0005 + 1e-9)  # the 1 mm grid
    for k, v in extra.items():
        np.testing.assert_array_equal(got[k], v)


def test_single_points_and_empty_cloud_equal_write_points(tmp_path):
    xyz, extra = _cloud(n=301, seed=4)
    write_points(tmp_path / "one.laz", xyz, epsg=32633, extra=extra)
    _chunked(tmp_path / "chunks.laz", xyz, extra, 1, epsg=32633)
    assert (tmp_path / "chunks.laz").read_bytes() == (tmp_path / "one.laz").read_bytes()
    empty = {k: v[:0] for k, v in extra.items()}
    write_points(tmp_path / "e1.laz", xyz[:0], epsg=32632, extra=empty)
    _chunked(tmp_path / "e2.laz", xyz[:0], empty, 10, epsg=32632)
    assert (tmp_path / "e2.laz").read_bytes() == (tmp_path / "e1.laz").read_bytes()


def test_bad_chunk_fails_and_leaves_no_file(tmp_path):
    xyz, extra = _cloud(n=1000)
    dest = tmp_path / "out.laz"
    dest.write_bytes(b"older complete file")
    types = {k: v.dtype for k, v in extra.items()}
    lo, hi = xyz[:500].min(axis=0), xyz[:500].max(axis=0)
    with pytest.raises(InputError, match="outside the bounds"):
        with open_point_writer(dest, mins=lo, maxs=hi, epsg=32632, extra_types=types) as w:
            w.write(xyz[:500], {k: v[:500] for k, v in extra.items()})
            w.write(xyz[500:], {k: v[500:] for k, v in extra.items()})  # beyond the bounds
    assert dest.read_bytes() == b"older complete file"  # untouched, no temporary left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.laz"]
    with pytest.raises(InputError, match="extra dimensions"):
        with open_point_writer(tmp_path / "b.laz", mins=lo, maxs=hi, epsg=32632, extra_types=types) as w:
            w.write(xyz[:10], {"sar_row": extra["sar_row"][:10]})
    assert not (tmp_path / "b.laz").exists()
    with pytest.raises(InputError, match="extension"):
        with open_point_writer(tmp_path / "c.txt", mins=lo, maxs=hi, epsg=32632):
            pass
    with pytest.raises(InputError, match="too large"):
        with open_point_writer(tmp_path / "d.laz", mins=lo, maxs=lo + 1e7, epsg=32632):
            pass


def test_read_chunks_with_extra_equal_read_points(tmp_path):
    xyz, extra = _cloud(n=5003, seed=2)
    write_points(tmp_path / "c.laz", xyz, epsg=32632, extra=extra)
    ref_xyz, ref_crs, ref_extra = read_points(tmp_path / "c.laz")
    crs, count, chunks = read_point_chunks(tmp_path / "c.laz", chunk_points=700, with_extra=True)
    parts = list(chunks)
    assert crs == ref_crs and count == 5003 and len(parts) == 8
    np.testing.assert_array_equal(np.concatenate([p[0] for p in parts]), ref_xyz)
    assert list(parts[0][1]) == list(ref_extra)  # the same names, in the same order
    for k, v in ref_extra.items():
        got = np.concatenate([p[1][k] for p in parts])
        assert got.dtype == v.dtype
        np.testing.assert_array_equal(got, v)


def test_points_follow_las_14_and_describe_themselves(tmp_path):
    """Point format 6 needs return numbers >= 1; the intensity is what the caller gives; the
    extra dimensions carry descriptions, the notes VLR their units and code tables, and a
    3-D CRS (ellipsoidal heights) is written as WKT2 and read back in 3-D (issue 17 item 3)."""
    import json

    import laspy

    from saropt.io.crs import ellipsoidal_crs
    from saropt.io.las_write import NOTES_RECORD_ID, NOTES_USER_ID

    xyz, extra = _cloud(n=1000, seed=2)
    intensity = np.arange(1000) * 60
    desc = {"sar_row": "SAR row of the source pixel [px]", "quality": "height consistency [m]"}
    notes = {"cost_id": {"1": "census"}, "intensity": "SAR amplitude x 12.5"}
    write_points(tmp_path / "one.laz", xyz, crs=ellipsoidal_crs(32632), extra=extra,
                 intensity=intensity, descriptions=desc, notes=notes)
    las = laspy.read(tmp_path / "one.laz")
    assert np.all(las.return_number == 1) and np.all(las.number_of_returns == 1)
    np.testing.assert_array_equal(las.intensity, intensity)
    def text(b):
        return bytes(b).rstrip(b"\0").decode()
    ebs = {text(s.name): text(s.description) for s in las.header.vlrs.get("ExtraBytesVlr")[0].extra_bytes_structs}
    assert ebs["sar_row"] == desc["sar_row"] and ebs["sar_col"] == ""
    note = [v for v in las.header.vlrs if v.user_id == NOTES_USER_ID and v.record_id == NOTES_RECORD_ID]
    assert json.loads(note[0].record_data) == notes
    _, crs, _ = read_points(tmp_path / "one.laz")
    assert len(crs.axis_info) == 3 and crs.to_2d().to_epsg() == 32632
    # chunked with the intensity: still the one-shot file, byte for byte
    with open_point_writer(tmp_path / "chunks.laz", mins=xyz.min(axis=0), maxs=xyz.max(axis=0),
                           crs=ellipsoidal_crs(32632), extra_types={k: v.dtype for k, v in extra.items()},
                           descriptions=desc, notes=notes) as w:
        for s in range(0, 1000, 333):
            w.write(xyz[s:s + 333], {k: v[s:s + 333] for k, v in extra.items()}, intensity[s:s + 333])
    assert (tmp_path / "chunks.laz").read_bytes() == (tmp_path / "one.laz").read_bytes()
    with pytest.raises(InputError, match="at most 32 characters"):
        write_points(tmp_path / "bad.laz", xyz, epsg=32632, extra=extra, descriptions={"quality": "x" * 33})
    with pytest.raises(InputError, match="0 .. 65535"):
        write_points(tmp_path / "bad.laz", xyz, epsg=32632, intensity=np.full(1000, 70000))
