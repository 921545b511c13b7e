"""The LiDAR surface of the adjustment from the points near the searched SAR rays only
(issue 8: memory bounded by the query pixels, not the area): the streamed subset holds exactly
the points near the rays, in metres as read_points gives them, and answers every ray search,
and the whole adjustment (saropt.adjustment.pair), as the whole cloud does."""

from __future__ import annotations

import json

import numpy as np
import pyproj
import pytest

from saropt.geodesy import lonlat_to_utm, utm_epsg
from saropt.io.las import read_points, write_points
from saropt.io.las_subset import read_points_near
from saropt.io.points import PointTable
from saropt.io.points import read_points as read_table
from saropt.io.points import write_points as write_table
from saropt.io.raster import read_raster, write_raster
from saropt.io.rpc_writers import write_rpc_json
from saropt.sensors.bias import BiasCorrectedModel, ImageBias
from saropt.adjustment.surface_heights import (
    SURFACE_RADIUS_M,
    PointSurface,
    ray_footprint,
    ray_surface_heights,
)
from saropt.adjustment.tiepoints.match import find_tie_points, tie_point_candidates
from saropt.adjustment.surfaces import load_surfaces
from saropt.io.rpc_readers import read_rpc
from tests.adjustment.conftest import (
    CFG,
    H0,
    LAT0,
    LON0,
    N_PX,
    TRUE_SHIFT,
    adjust_outputs,
    make_census_pair,
    pair_models,
)

#: LiDAR density of the test clouds [points / m^2] and their half extent [m]
DENSITY = 2.0
HALF_M = 180.0
#: byte offsets of max Z and min Z in a LAS 1.4 header (LAS 1.4 R15, table 3)
MAX_Z_BYTE, MIN_Z_BYTE = 211, 219


def _city(rng, x0, y0, *, relief_m=20.0):
    """Random LiDAR points [m] over a square around (x0, y0): a gentle ground with boxes
    ('buildings') up to ``relief_m`` high."""
    n = int(DENSITY * (2 * HALF_M) ** 2)
    x = x0 + rng.uniform(-HALF_M, HALF_M, n)
    y = y0 + rng.uniform(-HALF_M, HALF_M, n)
    z = H0 + 0.01 * (x - x0) + rng.normal(0, 0.02, n)
    for _ in range(40):
        cx, cy = rng.uniform(-HALF_M, HALF_M, 2)
        w, d = rng.uniform(8, 30, 2)
        inside = (np.abs(x - x0 - cx) < w) & (np.abs(y - y0 - cy) < d)
        z[inside] += rng.uniform(0.2, 1.0) * relief_m
    return np.column_stack([x, y, z])


def _brute_near(xyz, qx, qy, dist):
    """Rows of xyz within dist [m] of a query point, by brute force (chunks of points)."""
    q = np.column_stack([np.ravel(qx), np.ravel(qy)])
    keep = np.zeros(len(xyz), bool)
    for s in range(0, len(xyz), 20_000):
        d2 = ((xyz[s:s + 20_000, None, :2] - q[None]) ** 2).sum(-1).min(axis=1)
        keep[s:s + 20_000] = d2 <= dist**2
    return keep


@pytest.fixture(scope="module")
def cloud(tmp_path_factory):
    rng = np.random.default_rng(37)
    epsg = utm_epsg(LON0, LAT0)
    x0, y0 = lonlat_to_utm(LON0, LAT0, epsg)
    path = tmp_path_factory.mktemp("lidar") / "city.laz"
    write_points(path, _city(rng, x0, y0), epsg=epsg)
    return path, epsg


def _lines(rng, epsg, n=8, m=16):
    """n random straight polylines of m lon/lat points, 30 m long, inside the cloud."""
    x0, y0 = lonlat_to_utm(LON0, LAT0, epsg)
    start = rng.uniform(-120, 120, (n, 1, 2))
    ang = rng.uniform(0, np.pi, (n, 1))
    t = np.linspace(0, 30.0, m)[None, :]
    x = x0 + start[..., 0] + t * np.cos(ang)
    y = y0 + start[..., 1] + t * np.sin(ang)
    to = pyproj.Transformer.from_crs(epsg, 4326, always_xy=True)
    return to.transform(x, y)


def test_subset_holds_exactly_the_points_near_the_lines(cloud):
    path, epsg = cloud
    lon, lat = _lines(np.random.default_rng(1), epsg)
    calls = []

    def footprint(z0, z1):
        calls.append((z0, z1))
        return lon, lat

    near = read_points_near(path, footprint, 2.0, chunk_points=7_000)
    xyz, crs, _ = read_points(path)
    assert near.count == len(xyz) and near.passes == 1 and near.crs == crs
    assert near.z_range == (float(xyz[:, 2].min()), float(xyz[:, 2].max()))
    # the header range, a little wider, is what the footprint was asked for
    assert calls[0][0] <= near.z_range[0] and calls[0][1] >= near.z_range[1]
    qx, qy = pyproj.Transformer.from_crs(4326, crs, always_xy=True).transform(lon, lat)
    gap = np.hypot(np.diff(qx, axis=1), np.diff(qy, axis=1)).max()
    assert near.distance_m == pytest.approx(2.0 + 0.5 * gap)
    keep = _brute_near(xyz, qx, qy, near.distance_m)
    assert 100 < keep.sum() < 0.1 * len(xyz)
    np.testing.assert_array_equal(near.xyz, xyz[keep])  # same values, file order


def test_no_lines_keep_nothing_but_the_z_range(cloud):
    path, _ = cloud
    near = read_points_near(path, lambda z0, z1: (np.zeros((0, 5)), np.zeros((0, 5))), 2.0)
    xyz, _, _ = read_points(path)
    assert near.xyz.shape == (0, 3) and near.z_range == (xyz[:, 2].min(), xyz[:, 2].max())
    assert np.isnan(PointSurface(near.xyz, near.crs, z_range=near.z_range)(LON0, LAT0))


def test_subset_in_feet_is_converted_as_read_points_does(tmp_path):
    # Oregon GIC Lambert in international feet (PDAL's autzen CRS): x, y and z in feet
    ft = pyproj.CRS.from_epsg(2992)
    rng = np.random.default_rng(2)
    x0, y0 = 7_600_000.0, 700_000.0
    n = 30_000
    xyz_ft = np.column_stack([x0 + rng.uniform(0, 1000, n), y0 + rng.uniform(0, 1000, n),
                              rng.uniform(400, 500, n)])
    path = tmp_path / "feet.laz"
    write_points(path, xyz_ft, crs=ft)
    xyz, crs, _ = read_points(path)  # metres
    lon, lat = pyproj.Transformer.from_crs(ft, 4326, always_xy=True).transform(
        x0 + np.array([[200.0, 400.0, 600.0]]), y0 + np.array([[500.0, 500.0, 520.0]]))
    near = read_points_near(path, lambda z0, z1: (lon, lat), 5.0, chunk_points=4_000)
    assert near.crs == crs and near.z_range == (xyz[:, 2].min(), xyz[:, 2].max())
    assert 120 < near.z_range[0] < near.z_range[1] < 155  # 400-500 ft in metres
    qx, qy = pyproj.Transformer.from_crs(4326, crs, always_xy=True).transform(lon, lat)
    # the query points are 200 ft = 61 m apart: half of that widens the 5 m
    assert near.distance_m == pytest.approx(5.0 + 0.5 * 0.3048 * np.hypot(200.0, 20.0))
    keep = _brute_near(xyz, qx, qy, near.distance_m)
    assert keep.sum() > 100
    np.testing.assert_array_equal(near.xyz, xyz[keep])


def test_stale_header_z_range_reads_the_file_again(cloud, tmp_path):
    path, _ = cloud
    stale = tmp_path / "stale.laz"
    raw = bytearray(path.read_bytes())
    zmax = np.frombuffer(raw[MAX_Z_BYTE:MAX_Z_BYTE + 8], "<f8")[0]
    raw[MAX_Z_BYTE:MAX_Z_BYTE + 8] = np.float64(zmax - 10.0).tobytes()
    stale.write_bytes(bytes(raw))
    sar, _ = pair_models()
    rows, cols = np.array([40.0, 120.0, 200.0]), np.array([60.0, 120.0, 180.0])
    calls = []

    def footprint(z0, z1):
        calls.append((z0, z1))
        return ray_footprint(sar, rows, cols, (z0 - 5.0, z1 + 5.0), step_m=2.0)

    near = read_points_near(stale, footprint, 2.5)
    assert near.passes == 2 and calls[0][1] < zmax - 9.0
    xyz, crs, _ = read_points(path)
    assert calls[1] == near.z_range == (xyz[:, 2].min(), xyz[:, 2].max())
    # the second pass keeps what the footprint over the true range asks for
    lon, lat = footprint(*near.z_range)
    qx, qy = pyproj.Transformer.from_crs(4326, crs, always_xy=True).transform(lon, lat)
    keep = _brute_near(xyz, qx, qy, near.distance_m)
    assert keep.sum() > 100
    np.testing.assert_array_equal(near.xyz, xyz[keep])


def test_surface_from_the_subset_answers_ray_searches_as_the_whole_cloud(cloud):
    path, _ = cloud
    sar, _ = pair_models()
    rng = np.random.default_rng(3)
    rows = np.r_[rng.uniform(20, N_PX - 20, 40), np.round(rng.uniform(20, N_PX - 20, 40))]
    cols = np.r_[rng.uniform(20, N_PX - 20, 40), np.round(rng.uniform(20, N_PX - 20, 40))]
    xyz, crs, _ = read_points(path)
    whole = PointSurface(xyz, crs)
    h_range = (whole.z_range[0] - 5.0, whole.z_range[1] + 5.0)
    near = read_points_near(path, lambda z0, z1: ray_footprint(sar, rows, cols,
                                                               (z0 - 5.0, z1 + 5.0)),
                            SURFACE_RADIUS_M + 1.0, chunk_points=50_000)
    part = PointSurface(near.xyz, near.crs, z_range=near.z_range)
    assert part.z_range == whole.z_range
    assert len(near.xyz) < 0.5 * len(xyz)
    hint = rng.uniform(H0, H0 + 20.0, rows.size)
    hw, rw = ray_surface_heights(sar, rows, cols, whole, h_range, hint=hint)
    hp, rp = ray_surface_heights(sar, rows, cols, part, h_range, hint=hint)
    assert np.isfinite(hw).sum() > 60
    assert sum(r.size > 1 for r in rw) > 5  # layover: several roots on some rays
    np.testing.assert_array_equal(hp, hw)
    for a, b in zip(rp, rw):
        np.testing.assert_array_equal(a, b)
    # and every queried ground point directly, at the search's heights
    lon, lat = ray_footprint(sar, rows, cols, h_range)
    np.testing.assert_array_equal(part(lon, lat), whole(lon, lat))


def test_find_tie_points_with_its_candidates_given(pair):
    sar, opt, sar_img, opt_img = pair
    flat = lambda lon, lat: np.full(np.shape(lon), H0)
    kw = {"template_px": 15, "search_px": 8, "sar_smoothing_px": 1.0}
    cand = tie_point_candidates(sar_img, 30, **kw)
    kw.update(similarity="mi", min_score=0.3)
    assert cand[0].size > 10 and np.all(cand[0] == np.round(cand[0]))
    a = find_tie_points(sar_img, opt_img, sar, opt, n_candidates=30, h_range=(H0 - 5, H0 + 5),
                        surface=flat, **kw)
    b = find_tie_points(sar_img, opt_img, sar, opt, n_candidates=30, h_range=(H0 - 5, H0 + 5),
                        surface=flat, candidates=cand, **kw)
    assert a.n_candidates == b.n_candidates == cand[0].size and len(a) > 0
    for f in ("sar_row", "sar_col", "opt_row", "opt_col", "height_m", "score"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


@pytest.fixture(scope="module")
def relief_scene(pair, tmp_path_factory):
    """The written scene of tests/adjustment/test_pair.py, but a LiDAR with relief (0.5 m boxes
    on a tilted ground: the adjustment still works, heights differ from ray to ray)."""
    return _write_relief_scene(pair, tmp_path_factory.mktemp("relief"))


@pytest.fixture(scope="module")
def census_relief_scene(tmp_path_factory):
    """The same with the census pair of tests/adjustment/conftest.py."""
    return _write_relief_scene(make_census_pair(), tmp_path_factory.mktemp("census_relief"))


def _write_relief_scene(pair, d):
    sar, opt, sar_img, opt_img = pair
    rng = np.random.default_rng(8)
    truth = BiasCorrectedModel(opt, ImageBias.shift(*TRUE_SHIFT))
    write_rpc_json(d / "sar.rpc.json", sar)
    write_raster(d / "sar.tif", sar_img)
    write_raster(d / "optical.tif", opt_img, rpc=opt)
    for name, n in (("tie", 8), ("check", 20)):
        lon = LON0 + rng.uniform(-0.0011, 0.0011, n)
        lat = LAT0 + rng.uniform(-0.0007, 0.0007, n)
        sr, sc = sar.project(lon, lat, H0)
        orow, ocol = truth.project(lon, lat, H0)
        write_table(d / f"{name}.csv", PointTable(np.array([f"{name}{i}" for i in range(n)]),
                                                  sr, sc, orow, ocol))
    epsg = utm_epsg(LON0, LAT0)
    write_points(d / "lidar.laz", _city(rng, *lonlat_to_utm(LON0, LAT0, epsg), relief_m=0.5),
                 epsg=epsg)
    (d / "truth.json").write_text(json.dumps(
        {"optical_rpc_bias_px": {"row": TRUE_SHIFT[0], "col": TRUE_SHIFT[1]}}))
    return d, {"sar_rpc": d / "sar.rpc.json", "sar": d / "sar.tif",
               "optical": d / "optical.tif", "tie_points": d / "tie.csv",
               "check_points": d / "check.csv", "lidar": d / "lidar.laz", "srtm": None,
               "truth": d / "truth.json"}


def _same_from_subset(inputs, cfg, tmp_path):
    from saropt.adjustment import pair as adj
    outs = {}
    for whole in (False, True):
        o = tmp_path / ("whole" if whole else "subset")
        o.mkdir()
        outs[whole] = adjust_outputs(o)
        s = adj.adjust_pair(inputs, outs[whole], cfg, {"mean_height_m": H0}, whole_lidar=whole)
        outs[whole]["result"] = s
    sub, ref = outs[False]["result"], outs[True]["result"]
    assert ref["tie_points_used"] >= 5 and ref["auto_status"] == "ok"
    assert sub == ref
    for key in ("rpc_json", "rpb", "table3", "table4", "summary"):
        assert outs[False][key].read_bytes() == outs[True][key].read_bytes(), key
    return adj, ref


def test_adjust_script_census_plane_masks_same_result_from_the_subset(census_relief_scene,
                                                                       tmp_path):
    # census with plane masks reads the LiDAR a second time, near the templates only
    cfg = dict(CFG, auto_similarity="census", auto_min_score=0.2, auto_plane_tol_m=2.0)
    _, ref = _same_from_subset(census_relief_scene[1], cfg, tmp_path)
    assert ref["auto_plane_masks"] and ref["auto_tie_points_used"] >= 10
    assert abs(ref["auto_bias_row_px"] - TRUE_SHIFT[0]) < 0.2
    assert abs(ref["auto_bias_col_px"] - TRUE_SHIFT[1]) < 0.2


def test_adjust_script_same_result_from_the_subset(relief_scene, tmp_path):
    _, inputs = relief_scene
    adj, _ = _same_from_subset(inputs, CFG, tmp_path)
    # and the subset really is a part of the cloud
    tie, chk = (read_table(inputs[k], sar_shape=(N_PX, N_PX), opt_shape=(N_PX, N_PX))
                for k in ("tie_points", "check_points"))
    cand = adj.tie_point_candidates(read_raster(inputs["sar"])[0], **adj.candidate_kwargs(CFG))
    rows, cols = adj.query_pixels(tie, chk, cand, CFG)
    assert rows.size == 8 + 20 + cand[0].size
    part = load_surfaces(inputs["lidar"], None, read_rpc(inputs["sar_rpc"]),
                             rows, cols)["lidar"][0]
    full = load_surfaces(inputs["lidar"], None)["lidar"][0]
    assert part._z.size < 0.8 * full._z.size and part.z_range == full.z_range
