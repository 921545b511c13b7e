"""saropt.evaluation.blocks and the streaming path of saropt.evaluation.files (rule
evaluate; issue 8): the blockwise
evaluation equals the whole-cloud kd-tree bit for bit (synthetic and real LiDAR, block-border
points, empty blocks, halos with fewer than k points), kNN ties broken by coordinates, the
chunked LAS reader and the on-disk block store."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from affine import Affine

from saropt.errors import InputError
from saropt.evaluation.api import accuracy_report, knn_plane_distances
from saropt.evaluation.blocks import ArrayReference
from saropt.evaluation.reference import blockwise_accuracy_report
from saropt.evaluation.files import evaluate_files
from saropt.geodesy import lonlat_to_utm, transform_xy
from saropt.io.las import read_point_chunks, read_points, write_points
from saropt.io.point_bins import PointBlockStore
from tests.conftest import shared_file
from tests.evaluation.conftest import BLOCK_KEYS, E0, N0, make_clouds, make_lidar

def _assert_same(a, b):
    (ra, aa), (rb, ab) = a, b
    rb = {k: v for k, v in rb.items() if k not in BLOCK_KEYS}
    assert ra == rb  # every figure, bit for bit
    assert aa.keys() == ab.keys()
    for key in aa:
        np.testing.assert_array_equal(aa[key], ab[key], err_msg=key)


@pytest.fixture(scope="module")
def synthetic():
    ref = make_lidar()
    return ref, *make_clouds(ref)


@pytest.mark.parametrize("block,margin", [(40.0, None), (40.0, 0.0), (25.0, 9.0), (1000.0, None)])
def test_blockwise_equals_global_tree_synthetic(synthetic, block, margin):
    ref, pts, filt, srtm_z = synthetic
    whole = accuracy_report(pts, filt, ref, srtm_z)
    blocks = blockwise_accuracy_report(pts, filt, ArrayReference(ref), srtm_z,
                                       block_size_m=block, margin_m=margin)
    _assert_same(whole, blocks)
    info = blocks[0]["blocks"]
    if margin is not None and block < 100:
        # the outliers' k-th neighbours lie beyond a margin of a few metres
        assert info["reevaluated_points"] > 0
    assert whole[0]["outside_coverage"] >= 20  # the far points, and those over the hole
    assert np.all(np.isnan(whole[1]["distance"][60:80]))
    spread = whole[1]["inside"][80:680]
    assert 0.05 < 1.0 - spread.mean() < 0.5  # some of the spread points are outside


def test_block_border_points_are_evaluated_once(synthetic):
    ref, pts, filt, srtm_z = synthetic
    report, arrays = blockwise_accuracy_report(pts, filt, ArrayReference(ref), srtm_z,
                                               block_size_m=40.0)
    on_border = np.zeros(len(pts), bool)
    on_border[:60] = True
    assert np.isfinite(arrays["distance"][on_border & arrays["inside"]]).all()
    assert report["points"] == int(arrays["inside"].sum())  # no point lost or counted twice


def test_empty_blocks_are_not_loaded():
    """Blocks without reconstructed points are never read; points over blocks without LiDAR
    are outside coverage, not an error."""
    ref = make_lidar(hole=False)
    rng = np.random.default_rng(4)
    # queries only in the western third, plus a few over empty ground to the east
    west = ref[ref[:, 0] < E0 + 70.0]
    pts = west[rng.integers(0, len(west), 500)] + rng.normal(0, 0.3, (500, 3))
    pts[:10, 0] = E0 + 500.0
    srtm_z = pts[:, 2].copy()
    reference = ArrayReference(ref)
    got = blockwise_accuracy_report(pts, pts[10:], reference, srtm_z, block_size_m=40.0)
    _assert_same(accuracy_report(pts, pts[10:], ref, srtm_z), got)
    blocks_with_points = len(np.unique(np.floor(pts[:, :2] / 40.0), axis=0))
    assert got[0]["blocks"]["blocks"] == blocks_with_points
    # one load per block, plus the fallback rounds
    assert reference.loads >= blocks_with_points and reference.loads < 3 * blocks_with_points
    assert got[0]["outside_coverage"] == 10


def test_halo_with_fewer_than_k_points_falls_back():
    """A sparse patch: 3 LiDAR points within the margin of a block whose points lie within
    the coverage gap of them; their neighbours come from a wider halo, exactly."""
    dense = make_lidar(size=(80.0, 80.0), spacing=1.0, hole=False)
    sparse = np.array([[E0 + 300.0, N0 + 40.0, 505.0], [E0 + 301.5, N0 + 41.0, 505.2],
                       [E0 + 300.5, N0 + 42.5, 505.1]])
    ref = np.concatenate([dense, sparse])
    rng = np.random.default_rng(6)
    near_sparse = sparse[rng.integers(0, 3, 30)] + rng.normal(0, [1.0, 1.0, 0.2], (30, 3))
    near_dense = dense[rng.integers(0, len(dense), 300)] + rng.normal(0, 0.3, (300, 3))
    pts = np.concatenate([near_dense, near_sparse])
    srtm_z = pts[:, 2] + 1.0
    whole = accuracy_report(pts, pts, ref, srtm_z)
    blocks = blockwise_accuracy_report(pts, pts, ArrayReference(ref), srtm_z, block_size_m=40.0,
                                       margin_m=10.0)
    _assert_same(whole, blocks)
    assert whole[1]["inside"][-30:].all()  # the sparse patch's points are evaluated
    assert blocks[0]["blocks"]["widened_halos"] >= 1


def test_ties_broken_by_coordinates():
    """Reference points on an exact lattice and queries at cell centres: four neighbours at
    equal distance; the result must not depend on the order of the reference points."""
    x, y = np.meshgrid(np.arange(0.0, 30.0), np.arange(0.0, 30.0))
    ref = np.column_stack([x.ravel(), y.ravel(), 0.01 * x.ravel() ** 2])
    ref = np.concatenate([ref, ref[:50]])  # and exact duplicates
    q = np.column_stack([np.arange(3, 25) + 0.5, np.arange(3, 25) + 0.5, np.full(22, 1.0)])
    a = knn_plane_distances(q, ref)
    for seed in range(3):
        perm = np.random.default_rng(seed).permutation(len(ref))
        b = knn_plane_distances(q, ref[perm])
        np.testing.assert_array_equal(a.distance, b.distance)
        np.testing.assert_array_equal(a.normal, b.normal)
        c = knn_plane_distances(q, ref[perm], cloudcompare=True)
        np.testing.assert_array_equal(c.distance, knn_plane_distances(q, ref, cloudcompare=True).distance)


def test_block_store_round_trip(tmp_path):
    ref = make_lidar()
    store = PointBlockStore(tmp_path, 50.0)
    for part in np.array_split(ref, 7):
        store.add(part)
    assert store.count == len(ref) and sum(store.counts.values()) == len(ref)
    np.testing.assert_array_equal(store.mins, ref.min(axis=0))
    np.testing.assert_array_equal(store.maxs, ref.max(axis=0))
    box = (E0 + 33.0, N0 + 12.0, E0 + 170.5, N0 + 99.0)
    got = store.load_box(*box)
    want = ArrayReference(ref).load_box(*box)
    np.testing.assert_array_equal(got[np.lexsort(got.T[::-1])], want[np.lexsort(want.T[::-1])])
    assert store.load_box(E0 + 5000, N0, E0 + 5100, N0 + 10).shape == (0, 3)
    assert len(store.load_box(-1e9, -1e9, 1e9, 1e9)) == len(ref)  # more blocks than stored
    with pytest.raises(InputError, match="block size"):
        PointBlockStore(tmp_path, 0.0)
    with pytest.raises(InputError, match="does not exist"):
        PointBlockStore(tmp_path / "missing", 50.0)


def test_real_autzen_blockwise_equals_global(tmp_path):
    """PDAL's autzen (Oregon Lambert in international feet): read in chunks, converted to
    metres exactly as read_points does, binned on disk; blockwise = whole-cloud tree."""
    path = shared_file("lidar", "autzen_trim.laz")
    xyz, crs, extra = read_points(path)
    ccrs, count, chunks = read_point_chunks(path, chunk_points=17_000)
    assert ccrs == crs and count == len(xyz)
    store = PointBlockStore(tmp_path, 60.0)
    parts = []
    for c in chunks:
        parts.append(c)
        store.add(c)
    np.testing.assert_array_equal(np.concatenate(parts), xyz)  # feet -> metres, same bits
    assert 300 < np.ptp(xyz[:, 0]) < 400  # 1178 ft across: metres, not feet
    rng = np.random.default_rng(7)
    n = 6000
    pts = xyz[rng.integers(0, len(xyz), n)] + rng.normal(0, [0.5, 0.5, 0.8], (n, 3))
    pts[:300, 2] += rng.uniform(5.0, 30.0, 300)  # gross errors above the surface
    filt = pts[300:]
    ground = extra["classification"] == 2
    srtm_z = pts[:, 2] + rng.normal(0, 3.0, n)
    whole = accuracy_report(pts, filt, xyz, srtm_z)
    blocks = blockwise_accuracy_report(pts, filt, store, srtm_z, block_size_m=60.0)
    _assert_same(whole, blocks)
    assert blocks[0]["blocks"]["blocks"] > 10 and ground.any()


def _write_dem(path, pts, epsg):
    """An ellipsoidal DEM at 1" posts over the points: the ground plane of ``make_lidar`` + 1 m."""
    from saropt.io.dem import ELLIPSOID, write_dem

    lon, lat = transform_xy(pts[:, 0], pts[:, 1], epsg, 4326)
    step = 1.0 / 3600.0
    lon0, lat1 = lon.min() - 5 * step, lat.max() + 5 * step
    cols = int((lon.max() - lon0) / step) + 10
    rows = int((lat1 - lat.min()) / step) + 10
    tr = Affine(step, 0, lon0, 0, -step, lat1)
    cc, rr = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    e, n = lonlat_to_utm(tr.c + cc * step, tr.f - rr * step, epsg)
    z = 500.0 + 0.02 * (e - E0) + 0.01 * (n - N0) + 1.0
    write_dem(path, z, tr, vertical_datum=ELLIPSOID)


def test_evaluate_files_streams_and_cleans_up(tmp_path, synthetic, caplog):
    """evaluate_files' outputs equal the whole-cloud report on the same files, with the LiDAR
    in another CRS (reprojected chunk by chunk); its temporary block folder is removed."""
    from saropt.evaluation.api import reproject_points
    from saropt.io.dem import read_dem, sample_dem

    ref, pts, filt, _ = synthetic
    write_points(tmp_path / "lidar.laz", reproject_points(ref, 32632, 25832), epsg=25832)
    write_points(tmp_path / "points.laz", pts, epsg=32632)
    write_points(tmp_path / "filtered.laz", filt, epsg=32632)
    _write_dem(tmp_path / "srtm.tif", pts, 32632)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    out = tmp_path / "out"
    inputs = {k: str(tmp_path / f"{k}.{e}") for k, e in (
        ("points", "laz"), ("filtered", "laz"), ("lidar", "laz"), ("srtm", "tif"))}
    outputs = {"accuracy": str(out / "accuracy.json"), "distances": str(out / "distances.npz"),
               "summary": str(out / "summary_part.json")}
    out.mkdir()
    with caplog.at_level(logging.INFO, logger="saropt.evaluation.files"):
        report = evaluate_files(inputs, outputs, cfg={"knn": 6, "near_threshold_m": 1.0,
                                                      "block_size_m": 40.0},
                                area={}, cost="census", workers=1, tmp_root=str(scratch))
    assert list(scratch.iterdir()) == []  # the binned LiDAR is gone
    assert "binned" in caplog.text
    # the whole-cloud path on the same files
    xyz, crs, _ = read_points(tmp_path / "points.laz")
    lidar, lcrs, _ = read_points(tmp_path / "lidar.laz")
    lidar = reproject_points(lidar, lcrs, crs)
    f, _, _ = read_points(tmp_path / "filtered.laz")
    lon, lat = transform_xy(xyz[:, 0], xyz[:, 1], crs, 4326)
    srtm_z = sample_dem(read_dem(tmp_path / "srtm.tif"), lon, lat)
    want, arrays = accuracy_report(xyz, f, lidar, srtm_z)
    got = json.loads((out / "accuracy.json").read_text())
    assert got == json.loads(json.dumps(report))  # the report returned is the one written
    assert got["lidar_points"] == len(ref) and got["cost"] == "census"
    for key in ("original", "original_cloudcompare", "filtered", "srtm", "table5", "points",
                "near_fraction"):
        assert got[key] == json.loads(json.dumps(want[key])), key
    with np.load(out / "distances.npz") as npz:
        for key, a in arrays.items():
            np.testing.assert_array_equal(npz[key], a, err_msg=key)
    part = json.loads((out / "summary_part.json").read_text())["accuracy"]["census"]
    assert part["original"]["q50"] == want["original"]["q50"]


@pytest.mark.parametrize("name,crs", [("autzen_trim.las", None), ("warsaw_small.las", 2180)])
def test_chunked_reader_equals_read_points(name, crs):
    """Same values, bit for bit, as read_points; the same CRS rules (warsaw_small.las has an
    empty WKT record and needs crs=)."""
    path = shared_file("lidar", name)
    xyz, xcrs, _ = read_points(path, crs=crs)
    ccrs, count, chunks = read_point_chunks(path, crs=crs, chunk_points=25_000)
    assert ccrs == xcrs and count == len(xyz)
    np.testing.assert_array_equal(np.concatenate(list(chunks)), xyz)
    if crs is not None:
        with pytest.raises(InputError, match="CRS"):
            read_point_chunks(path)
    with pytest.raises(InputError, match="not found"):
        read_point_chunks(path.with_name("missing.laz"))
