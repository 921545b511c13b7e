"""Bounded-memory tile merges (issue 8): the chunked height_map_summary and the merges that
hold one tile at a time (_tile_io.merge_raster_files / merge_cloud_files) give exactly the
one-shot results (the whole-image code they replaced)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from saropt import tiling
from saropt.errors import InputError
from saropt.io.raster import write_raster
from saropt.matching.epipolar_volume import height_map_summary
from saropt.sensors.rpc import RPCModel

SCRIPTS = Path(__file__).resolve().parents[1] / "workflow" / "scripts"
LON0, LAT0 = 11.57, 48.14
SHAPE = (60, 70)


def _tile_io():
    spec = importlib.util.spec_from_file_location("t73_tile_io", SCRIPTS / "_tile_io.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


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


def test_merge_raster_files_equals_merge_rasters(tmp_path):
    io = _tile_io()
    shape = (53, 67)
    tiles = tiling.tile_layout(shape, 20, 4)
    rng = np.random.default_rng(5)
    arrays, paths = [], []
    for t in tiles:
        a = rng.normal(size=t.outer_shape).astype(np.float32)
        arrays.append(a)
        paths.append(write_raster(tmp_path / f"{t.name}.tif", a, nodata=-9999.0))
    merged, meta = io.merge_raster_files(shape, tiles, paths)
    expected = tiling.merge_rasters(shape, tiles, arrays, fill=-9999.0)
    assert merged.dtype == expected.dtype == np.float32
    np.testing.assert_array_equal(merged, expected)
    assert meta["nodata"] == -9999.0
    with pytest.raises(InputError, match="outer window shape"):
        io.merge_raster_files(shape, tiles[::-1], paths)
    with pytest.raises(InputError, match="rasters"):
        io.merge_raster_files(shape, tiles, paths[:-1])


class _Cloud:
    def __init__(self, xyz, lonlat, extra):
        self.xyz, self.lonlat, self.extra = xyz, lonlat, extra


def test_merge_cloud_files_equals_merge_and_sort(tmp_path):
    io = _tile_io()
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
                 "quality": rng.random(n).astype(np.float32)}
        xyz, lonlat = rng.normal(size=(n, 3)), rng.normal(size=(n, 2))
        io.write_cloud_npz(p, _Cloud(xyz, lonlat, extra), epsg=32632, origin=t.outer[::2])
        clouds.append((xyz, extra, lonlat))
        paths.append(p)
    xyz, lonlat, extra, epsgs = io.merge_cloud_files(tiles, paths)
    # the code it replaced: merge_point_clouds with lon / lat as extras, then a lexsort
    ref_xyz, ref = tiling.merge_point_clouds(
        tiles, [(x, {**e, "_lon": ll[:, 0], "_lat": ll[:, 1]}) for x, e, ll in clouds])
    order = np.lexsort((ref["sar_col"], ref["sar_row"]))
    ref_xyz, ref = ref_xyz[order], {k: v[order] for k, v in ref.items()}
    ref_lonlat = np.column_stack([ref.pop("_lon"), ref.pop("_lat")])
    assert epsgs == {32632}
    assert len(xyz) == len(ref_xyz) > 0
    np.testing.assert_array_equal(xyz, ref_xyz)
    np.testing.assert_array_equal(lonlat, ref_lonlat)
    assert list(extra) == list(ref) == sorted(io.CLOUD_EXTRA)
    for k in ref:
        assert extra[k].dtype == ref[k].dtype
        np.testing.assert_array_equal(extra[k], ref[k])
    pix = extra["sar_row"].astype(np.int64) * shape[1] + extra["sar_col"]
    assert np.all(np.diff(pix) > 0)  # SAR row-major, no pixel twice
    with pytest.raises(InputError, match="window origin"):
        io.merge_cloud_files(tiles[::-1], paths)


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


@pytest.mark.parametrize("strip_points", [1, 37, 500, 10**6])
def test_dsm_by_strips_equals_grid_dsm(strip_points):
    from saropt.reconstruct import grid_dsm

    spec = importlib.util.spec_from_file_location("t73_merge_rec", SCRIPTS / "merge_reconstruct_tiles.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(13)
    n = 3000
    xyz = np.column_stack([691_000.3 + rng.uniform(0, 40, n), 5_335_000.7 + rng.uniform(0, 30, n),
                           500 + rng.normal(0, 5, n)])
    xyz[:40, :2] = xyz[40:80, :2]  # cells with several points (median of even and odd runs)
    dsm, gt = mod.grid_dsm_by_strips(xyz, 0.7, strip_points)
    ref, ref_gt = grid_dsm(xyz, 0.7)
    assert gt == ref_gt
    np.testing.assert_array_equal(dsm, ref)
    assert np.isnan(ref).any() and np.isfinite(ref).sum() > 1000
    with pytest.raises(InputError, match="non-empty"):
        mod.grid_dsm_by_strips(np.empty((0, 3)), 0.7, strip_points)
