"""Bounded-memory tile merges (issue 8): the chunked and band-by-band height-map figures
(saropt.matching.height_summary), the match merge in strips of rows (merge_match_tiles.py),
the streamed reconstruct merge (saropt.tiling.cloud_merge.TileCloudStream) and the DSM made block by block
(saropt.io.dsm_bins) give exactly the one-shot results (the whole-image code they replaced)."""

from __future__ import annotations


import numpy as np
import pytest

from saropt import tiling
from saropt.errors import InputError
from saropt.io.raster import read_raster, write_raster
from saropt.matching.epipolar_volume import height_map_summary
from saropt.sensors.rpc import RPCModel
from tests.conftest import SCRIPTS

LON0, LAT0 = 11.57, 48.14
SHAPE = (60, 70)


def _tile_io():
    """The tile file plumbing and the script runner, under one name as the tests use them."""
    from types import SimpleNamespace

    from saropt.io import dem_windows, tile_files

    from tests.conftest import load_script, snakemake_like

    return SimpleNamespace(**vars(tile_files), WindowedDEMSampler=dem_windows.WindowedDEMSampler,
                           load_script=load_script, snakemake_like=snakemake_like)


def _script_module(name):
    from tests.conftest import load_script

    return load_script(SCRIPTS / f"{name}.py")


def _rpc(shape):
    """Image coordinates nearly linear in lon, lat, h, with a cross term so that Newton iterates."""
    line, samp = [0.0] * 20, [0.0] * 20
    line[2], line[3], line[4] = -1.1, -0.2, 0.03
    samp[1], samp[3], samp[4] = 0.75, 0.15, -0.02
    den = [1.0] + [0.0] * 19
    d = {"LINE_OFF": shape[0] / 2, "SAMP_OFF": shape[1] / 2, "LAT_OFF": LAT0, "LONG_OFF": LON0,
         "HEIGHT_OFF": 500.0, "LINE_SCALE": shape[0] / 2, "SAMP_SCALE": shape[1] / 2, "LAT_SCALE": 0.001,
         "LONG_SCALE": 0.001, "HEIGHT_SCALE": 500.0, "LINE_NUM_COEFF": line, "LINE_DEN_COEFF": den,
         "SAMP_NUM_COEFF": samp, "SAMP_DEN_COEFF": den}  # fmt: skip
    return RPCModel(d, shape=shape, height_range=(0.0, 1000.0))


def _truth(lon, lat):
    """A smooth surface with a void (NaN) in one corner [m]."""
    x, y = (lon - LON0) / 0.001, (lat - LAT0) / 0.001
    h = 500.0 + 3.0 * np.sin(4 * x) + 2.0 * np.cos(3 * y)
    return np.where((x > 0.6) & (y > 0.6), np.nan, h)


def _one_shot(model, height, valid, truth_at):
    """The whole-image height_map_summary that the chunked one replaced."""
    valid = np.asarray(valid, bool) & np.isfinite(height)
    out = {"valid_fraction": float(valid.mean()), "valid_pixels": int(valid.sum())}
    rr, cc = np.nonzero(valid)
    h = height[rr, cc].astype(np.float64)
    lon, lat = model.localize(rr.astype(float), cc.astype(float), h, check_validity=False)
    err = np.abs(h - np.asarray(truth_at(lon, lat), float))
    err = err[np.isfinite(err)]
    out["truth_pixels"] = int(err.size)
    out["median_abs_height_error_m"] = float(np.median(err))
    for tol in (1, 2, 5):
        out[f"within_{tol}m"] = float((err <= tol).mean())
    return out


@pytest.mark.parametrize("chunk_px", [1, 5, 69, 70, 71, 333, 10**9])
def test_chunked_height_map_summary_equals_one_shot(chunk_px):
    rng = np.random.default_rng(3)
    model = _rpc(SHAPE)
    height = (500.0 + rng.normal(0.0, 3.0, SHAPE)).astype(np.float32)
    height[rng.random(SHAPE) < 0.05] = np.nan
    valid = rng.random(SHAPE) > 0.2
    valid[10:14] = False  # whole rows without a valid pixel
    expected = _one_shot(model, height, valid, _truth)
    got = height_map_summary(model, height, valid, _truth, chunk_px=chunk_px)
    assert got == expected  # the same figures to the last bit, in the same key order
    assert list(got) == list(expected)
    assert 0 < got["truth_pixels"] < got["valid_pixels"]  # the void is excluded, as one-shot


def test_height_map_summary_without_truth_or_valid_pixels():
    model = _rpc(SHAPE)
    height = np.full(SHAPE, 500.0, np.float32)
    assert height_map_summary(model, height, np.zeros(SHAPE, bool), _truth, chunk_px=7) == \
        {"valid_fraction": 0.0, "valid_pixels": 0}
    got = height_map_summary(model, height, np.ones(SHAPE, bool), None, chunk_px=7)
    assert got == {"valid_fraction": 1.0, "valid_pixels": SHAPE[0] * SHAPE[1]}
    with pytest.raises(InputError, match="chunk_px"):
        height_map_summary(model, height, np.ones(SHAPE, bool), _truth, chunk_px=0)


def test_merge_match_strips_equal_merge_rasters(tmp_path):
    from saropt.io.raster_strips import raster_info

    from saropt.tiling import merge_match as mm
    shape = (53, 67)
    tiles = tiling.tile_layout(shape, 20, 4)
    rng = np.random.default_rng(5)
    arrays, paths = [], {}
    for t in tiles:
        a = rng.normal(size=t.outer_shape).astype(np.float32)
        arrays.append(a)
        paths[t.name] = write_raster(tmp_path / f"{t.name}.tif", a, nodata=-9999.0)
    meta = raster_info(paths[tiles[0].name])
    for strip in (7, 20, 256):  # strips across, along and beyond the tiles' cores
        merged = np.concatenate([mm.band_of(shape, band, paths, meta)
                                 for band in mm.core_bands(shape, tiles, strip_rows=strip)])
        expected = tiling.merge_rasters(shape, tiles, arrays, fill=-9999.0)
        assert merged.dtype == expected.dtype == np.float32
        np.testing.assert_array_equal(merged, expected)
    swapped = dict(zip(paths, list(paths.values())[::-1]))
    with pytest.raises(InputError, match="outer window shape"):
        for band in mm.core_bands(shape, tiles):
            mm.band_of(shape, band, swapped, meta)


class _Cloud:
    def __init__(self, xyz, lonlat, extra):
        self.xyz, self.lonlat, self.extra = xyz, lonlat, extra


def _cloud_merge():
    from saropt.tiling import cloud_merge

    return cloud_merge


@pytest.mark.parametrize("chunk_points", [1, 40, 333, 10**6])
def test_streamed_cloud_merge_equals_merge_and_sort(tmp_path, chunk_points):
    io, cm = _tile_io(), _cloud_merge()
    shape = (41, 57)
    tiles = tiling.tile_layout(shape, 16, 5)
    rng = np.random.default_rng(11)
    clouds, paths = [], []
    for i, t in enumerate(tiles):
        p = tmp_path / f"{t.name}.npz"
        if i == 1:  # an empty tile
            io.write_cloud_npz(p, None, epsg=32632, origin=t.outer[::2])
            clouds.append((np.empty((0, 3)), {k: np.empty(0, v) for k, v in io.CLOUD_EXTRA.items()},
                           np.empty((0, 2))))
            paths.append(p)
            continue
        rr, cc = np.mgrid[t.outer[0]:t.outer[1], t.outer[2]:t.outer[3]]
        pick = rng.random(rr.shape) > 0.3  # not every pixel has a point
        rr, cc = rr[pick], cc[pick]
        perm = rng.permutation(rr.size)  # tiles need not be in SAR order
        rr, cc = rr[perm], cc[perm]
        n = rr.size
        extra = {"sar_row": rr.astype(np.int32), "sar_col": cc.astype(np.int32),
                 "cost_id": rng.integers(0, 3, n).astype(np.uint8),
                 "quality": rng.random(n).astype(np.float64 if i == 2 else np.float32)}  # types merge
        xyz, lonlat = rng.normal(size=(n, 3)), rng.normal(size=(n, 2))
        io.write_cloud_npz(p, _Cloud(xyz, lonlat, extra), epsg=32632, origin=t.outer[::2])
        clouds.append((xyz, extra, lonlat))
        paths.append(p)
    work = tmp_path / "work"
    work.mkdir()
    stream = cm.TileCloudStream(tiles, paths, work)
    parts = list(stream.chunks(chunk_points))
    xyz = np.concatenate([c[0] for c in parts])
    lonlat = np.concatenate([c[1] for c in parts])
    extra = {k: np.concatenate([c[2][k] for c in parts]) for k in parts[0][2]}
    # the one-shot merge it replaced: merge_point_clouds with lon / lat as extras, then a lexsort
    ref_xyz, ref = tiling.merge_point_clouds(
        tiles, [(x, {**e, "_lon": ll[:, 0], "_lat": ll[:, 1]}) for x, e, ll in clouds])
    order = np.lexsort((ref["sar_col"], ref["sar_row"]))
    ref_xyz, ref = ref_xyz[order], {k: v[order] for k, v in ref.items()}
    ref_lonlat = np.column_stack([ref.pop("_lon"), ref.pop("_lat")])
    assert stream.epsgs == {32632}
    assert stream.count == len(xyz) == len(ref_xyz) > 0
    np.testing.assert_array_equal(stream.mins, ref_xyz.min(axis=0))  # exact bounds for the LAZ header
    np.testing.assert_array_equal(stream.maxs, ref_xyz.max(axis=0))
    np.testing.assert_array_equal(xyz, ref_xyz)
    np.testing.assert_array_equal(lonlat, ref_lonlat)
    assert list(extra) == list(ref) == stream.keys == sorted(io.CLOUD_EXTRA)
    assert extra["quality"].dtype == np.float64  # np.result_type over the tiles, as one-shot
    for k in ref:
        assert extra[k].dtype == ref[k].dtype
        np.testing.assert_array_equal(extra[k], ref[k])
    pix = extra["sar_row"].astype(np.int64) * shape[1] + extra["sar_col"]
    assert np.all(np.diff(pix) > 0)  # SAR row-major, no pixel twice
    if chunk_points < 10**6:
        assert len(parts) > 1
        assert max(len(c[0]) for c in parts) <= max(chunk_points, shape[1])  # a band, or one SAR row
    with pytest.raises(InputError, match="window origin"):
        cm.TileCloudStream(tiles[::-1], paths, work)


@pytest.mark.parametrize("crs, res, datum", [(32632, 0.37, "ellipsoid"), (4326, 3e-6, "ellipsoid"),
                                             (4326, 3e-6, "egm96")])
def test_windowed_truth_sampler_equals_sample_dem(tmp_path, crs, res, datum):
    from affine import Affine

    from saropt.io.dem import read_dem, sample_dem, write_dem

    io = _tile_io()
    rng = np.random.default_rng(7)
    heights = 500.0 + rng.normal(0.0, 5.0, (90, 110))
    heights[20:25, 30:33] = np.nan  # voids
    if crs == 4326:
        x0, y0 = LON0, LAT0
    else:
        x0, y0 = 691_000.3, 5_335_000.1
    path = write_dem(tmp_path / "truth.tif", heights, Affine(res, 0.0, x0, 0.0, -res, y0),
                     vertical_datum=datum, crs=crs)
    # points over the grid, a few beyond it; in lon / lat
    u = rng.uniform(-3, 113, 4000) * res + x0
    v = np.sort(y0 - rng.uniform(-3, 93, 4000) * res)  # calls on bands of rows: windows inside the grid
    if crs == 4326:
        lon, lat = u, v
    else:
        import pyproj

        lon, lat = pyproj.Transformer.from_crs(crs, 4326, always_xy=True).transform(u, v)
    expected = sample_dem(read_dem(path), lon, lat)
    with io.WindowedDEMSampler(path) as sampler:
        assert (sampler._whole is None) == (datum == "ellipsoid")  # EGM96 heights: read whole
        got = np.concatenate([sampler(lon[i:i + 300], lat[i:i + 300]) for i in range(0, lon.size, 300)])
    np.testing.assert_array_equal(got, expected)  # bit for bit, NaN where sample_dem has NaN
    assert np.isnan(expected).any() and np.isfinite(expected).sum() > 3000


def _dsm_points(n=3000, seed=13):
    rng = np.random.default_rng(seed)
    xyz = np.column_stack([691_000.3 + rng.uniform(0, 40, n), 5_335_000.7 + rng.uniform(0, 30, n),
                           500 + rng.normal(0, 5, n)])
    xyz[:40, :2] = xyz[40:80, :2]  # cells with several points (median of even and odd runs)
    xyz[80:90, 0] = 691_000.0 + 0.1 * np.arange(10)  # on cell edges: floor's exact side matters
    xyz[90:100, 1] = 5_335_030.0 - 0.1 * np.arange(10)
    return xyz


@pytest.mark.parametrize("block_px", [7, 37, 256, 10**4])
def test_dsm_by_blocks_equals_grid_dsm(tmp_path, block_px):
    from saropt.reconstruction.dsm import DSMGrid
    from saropt.io.dsm_bins import DSMBlockBins
    from saropt.reconstruction.points import DSM_NODATA, grid_dsm

    xyz = _dsm_points()
    ref, ref_gt = grid_dsm(xyz, 0.1)  # 300 x 400 cells: several 256-cell blocks
    grid = DSMGrid.around(xyz.min(axis=0), xyz.max(axis=0), 0.1)  # from the bounds alone
    assert grid.transform == ref_gt and (grid.rows, grid.cols) == ref.shape
    bins = DSMBlockBins(tmp_path, grid, block_px)
    for s in range(0, len(xyz), 700):  # points arrive in chunks
        bins.add(xyz[s:s + 700])
    got = tmp_path / "blocks.tif"
    valid = bins.write_geotiff(got, crs=32632, nodata=DSM_NODATA, tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
    dsm, meta = read_raster(got)
    expected = np.where(np.isfinite(ref), ref, DSM_NODATA).astype(np.float32)
    np.testing.assert_array_equal(dsm, expected)  # every cell's median, bit for bit
    assert valid == int(np.isfinite(ref).sum()) and np.isnan(ref).any() and valid > 1000
    assert meta["transform"].to_gdal() == ref_gt
    if block_px == 256:  # the GeoTIFF's own blocks: the file write_raster writes, byte for byte
        from affine import Affine

        one = write_raster(tmp_path / "one.tif", expected, crs=32632, transform=Affine.from_gdal(*ref_gt),
                           nodata=DSM_NODATA, tags={"VERTICAL_DATUM": "WGS84_ELLIPSOID"})
        assert got.read_bytes() == one.read_bytes()
    with pytest.raises(InputError, match="outside the DSM grid"):
        bins.add(xyz[:1] + [100.0, 0.0, 0.0])
    with pytest.raises(InputError, match="bounds"):
        DSMGrid.around(None, None, 0.1)


@pytest.mark.parametrize("chunk_points", [97, 2500, 10**6])
def test_streamed_srtm_filter_writes_the_one_shot_file(tmp_path, chunk_points):
    """filter_srtm_files (rule filter_srtm) in two passes over chunks writes, byte for byte,
    what the one-shot version (read_points, mask, write_points of the kept points) wrote."""
    from affine import Affine

    from saropt.evaluation.api import srtm_filter_mask
    from saropt.evaluation.filter_files import filter_srtm_files
    from saropt.geodesy import transform_xy, utm_to_lonlat
    from saropt.io.dem import read_dem, sample_dem, write_dem
    from saropt.io.las import extra_dimensions, read_points, write_points

    rng = np.random.default_rng(17)
    n, epsg = 5000, 32632
    e0, n0 = 691_000.0, 5_335_000.0
    xyz = np.column_stack([e0 + rng.uniform(0, 300, n), n0 + rng.uniform(0, 300, n), 0.0 * np.ones(n)])
    lon, lat = utm_to_lonlat(xyz[:, 0], xyz[:, 1], epsg)
    dem_h = 480.0 + rng.normal(0.0, 1.0, (30, 30))
    dem_h[3:5, 3:5] = np.nan  # voids: their points are dropped
    srtm = write_dem(tmp_path / "srtm.tif", dem_h,
                     Affine(1 / 3600, 0, float(lon.min()) - 0.001, 0, -1 / 3600, float(lat.max()) + 0.001))
    z_srtm = sample_dem(read_dem(srtm), lon, lat)
    xyz[:, 2] = np.where(np.isfinite(z_srtm), z_srtm, 500.0) + rng.normal(0.0, 6.0, n)  # some beyond 5 m
    extra = {"sar_row": rng.integers(0, 999, n).astype(np.int32), "quality": rng.random(n).astype(np.float32)}
    points = tmp_path / "points.laz"
    write_points(points, xyz, epsg=epsg, extra=extra)
    # the one-shot filter it replaced
    pts, crs, ex = read_points(points)
    plon, plat = transform_xy(pts[:, 0], pts[:, 1], crs, 4326)
    keep = srtm_filter_mask(pts[:, 2], sample_dem(read_dem(srtm), plon, plat), 5.0)
    assert 0.2 * n < keep.sum() < 0.9 * n
    write_points(tmp_path / "one.laz", pts[keep], crs=crs, extra={k: v[keep] for k, v in extra_dimensions(ex).items()})
    counts = filter_srtm_files({"points": points, "srtm": srtm}, {"filtered": tmp_path / "f.laz"},
                               threshold_m=5.0, chunk_points=chunk_points)
    assert counts == {"points": n, "kept": int(keep.sum())}
    assert (tmp_path / "f.laz").read_bytes() == (tmp_path / "one.laz").read_bytes()


@pytest.mark.parametrize("bands", [[(0, SHAPE[0])], [(0, 1), (1, 13), (13, SHAPE[0])],
                                   [(a, min(a + 7, SHAPE[0])) for a in range(0, SHAPE[0], 7)]])
def test_height_error_accumulator_by_bands_equals_the_whole_summary(tmp_path, bands):
    from saropt.io.point_bins import RawColumn
    from saropt.matching.height_summary import HeightErrorAccumulator

    rng = np.random.default_rng(4)
    model = _rpc(SHAPE)
    height = (500.0 + rng.normal(0.0, 3.0, SHAPE)).astype(np.float32)
    height[rng.random(SHAPE) < 0.05] = np.nan
    valid = rng.random(SHAPE) > 0.2
    for truth in (_truth, None):
        acc = HeightErrorAccumulator(model, truth, RawColumn(tmp_path / f"e{truth is None}.f8"),
                                     chunk_px=50)
        for a, b in reversed(bands):  # any order
            acc.add(height[a:b], valid[a:b], a)
        expected = height_map_summary(model, height, valid, truth)
        assert acc.summary() == expected and list(acc.summary()) == list(expected)
    # an even and an odd number of errors: the median of two middle values, or the middle one
    for n in (6, 7):
        acc = HeightErrorAccumulator(model, lambda lon, lat: np.full(np.shape(lon), 500.0),
                                     RawColumn(tmp_path / f"n{n}.f8"))
        h = np.full((1, n), 500.0, np.float32) + np.arange(n, dtype=np.float32)
        acc.add(h, np.ones((1, n), bool), 0)
        assert acc.summary()["median_abs_height_error_m"] == float(np.median(np.arange(n)))


def test_merge_match_core_bands_cover_every_row_once():
    from saropt.tiling import merge_match as mm
    shape = (530, 670)
    tiles = tiling.tile_layout(shape, 200, 40)
    bands = mm.core_bands(shape, tiles, strip_rows=64)
    assert bands[0][0] == 0 and bands[-1][1] == shape[0]
    assert all(b[1] == n[0] for b, n in zip(bands[:-1], bands[1:]))
    assert all(b[1] - b[0] <= 64 for b in bands)
    for a, b, ts in bands:  # the tiles of a strip tile its columns exactly
        assert [t.core[2] for t in ts][0] == 0 and ts[-1].core[3] == shape[1]
        assert all(t.core[0] <= a and t.core[1] >= b for t in ts)
