"""saropt.evaluation.api: kNN-plane distances (paper 3.5), Tables 5-6 statistics, SRTM filter,
agreement with CloudCompare, injected offsets on a real LiDAR cloud."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pyproj
import pytest

from saropt.errors import InputError
from saropt.evaluation.api import (
    axis_statistics,
    build_reference_tree,
    distance_quantiles,
    knn_plane_distances,
    knn_plane_distances_loop,
    reproject_points,
    srtm_filter_mask,
)
from tests.conftest import shared_file

#: vectorised and per-point implementations do the same arithmetic [m]
IMPLEMENTATION_TOL_M = 1e-9
#: exact plane, exact offsets: only rounding [m]
EXACT_TOL_M = 1e-9
#: the issue's criterion: median agreement with CloudCompare [m]
CLOUDCOMPARE_MEDIAN_TOL_M = 1e-3
#: CloudCompare stores coordinates as float32 (after our shift to the cloud's mean,
#: coordinates of a few hundred metres: ~3e-5 m resolution), so single points differ a bit [m]
CLOUDCOMPARE_POINT_TOL_M = 1e-3
#: injected vertical offset on ground points, relative: the local planes are nearly level
#: (median n_z 0.998) and a moved point picks up slightly different neighbours; measured
#: 0.2 % at 0.25 m and 1 m, so 0.5 % [-]
OFFSET_REL_TOL = 5e-3
CLOUDCOMPARE = shutil.which("CloudCompare")


def _city(seed=0, spacing=0.5, noise=0.02):
    """A LiDAR-like sampling of ground with a gentle slope and two flat-roofed boxes."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(0, 120, spacing), np.arange(0, 100, spacing))
    x = x.ravel() + rng.uniform(-0.1, 0.1, x.size)
    y = y.ravel() + rng.uniform(-0.1, 0.1, y.size)
    z = 500.0 + 0.02 * x + 0.01 * y
    for x0, y0, w, d, h in ((20, 20, 30, 20, 18.0), (70, 50, 25, 35, 30.0)):
        inside = (x > x0) & (x < x0 + w) & (y > y0) & (y < y0 + d)
        z[inside] += h
    z += rng.normal(0, noise, z.size)
    return np.column_stack([x + 690000.0, y + 5334000.0, z])


def test_vectorised_matches_loop():
    ref = _city(spacing=2.0)
    rng = np.random.default_rng(1)
    q = ref[rng.integers(0, len(ref), 300)] + rng.normal(0, 0.8, (300, 3))
    d = knn_plane_distances(q, ref).distance
    np.testing.assert_allclose(d, knn_plane_distances_loop(q, ref), atol=IMPLEMENTATION_TOL_M)


def test_exact_tilted_plane_distance_and_components():
    # reference: a tilted plane z = 0.3 x - 0.2 y (normal (-0.3, 0.2, 1) / |.|)
    x, y = np.meshgrid(np.arange(-20.0, 20.0), np.arange(-20.0, 20.0))
    ref = np.column_stack([x.ravel(), y.ravel(), 0.3 * x.ravel() - 0.2 * y.ravel()])
    n = np.array([-0.3, 0.2, 1.0]) / np.sqrt(0.09 + 0.04 + 1.0)
    rng = np.random.default_rng(2)
    base = np.column_stack([rng.uniform(-10, 10, 200), rng.uniform(-10, 10, 200)])
    base = np.column_stack([base, 0.3 * base[:, 0] - 0.2 * base[:, 1]])
    offset = rng.uniform(-2.0, 2.0, 200)
    q = base + offset[:, None] * n
    pd = knn_plane_distances(q, ref)
    np.testing.assert_allclose(pd.distance, offset, atol=EXACT_TOL_M)
    np.testing.assert_allclose(pd.components, offset[:, None] * n, atol=EXACT_TOL_M)
    np.testing.assert_allclose(pd.normal, np.broadcast_to(n, (200, 3)), atol=EXACT_TOL_M)


def test_statistics_by_hand():
    comp = np.array([[1.0, 0.0, -2.0], [3.0, 0.0, 2.0]])
    s = axis_statistics(comp)
    assert s["x"] == {"mean": 2.0, "std": 1.0, "rmse": np.sqrt((1 + 9) / 2)}
    assert s["z"]["mean"] == 0.0 and s["z"]["std"] == 2.0 and s["z"]["rmse"] == 2.0
    q = distance_quantiles(np.array([-4.0, 1.0, -2.0, 3.0, np.nan]))  # |d| = 1, 2, 3, 4
    assert q == {"q25": 1.75, "q50": 2.5, "q75": 3.25, "mean": 2.5, "points": 4}


def test_empty_and_bad_inputs():
    ref = _city(spacing=4.0)
    with pytest.raises(InputError, match="empty"):
        knn_plane_distances(np.zeros((0, 3)), ref)
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        knn_plane_distances(np.zeros((5, 2)), ref)
    with pytest.raises(InputError, match="at least"):
        build_reference_tree(ref[:4])
    with pytest.raises(InputError, match="no finite"):
        distance_quantiles(np.array([np.nan]))


def test_srtm_filter_mask():
    z = np.array([100.0, 104.9, 106.0, 95.0, 100.0])
    zs = np.array([100.0, 100.0, 100.0, 100.0, np.nan])
    np.testing.assert_array_equal(srtm_filter_mask(z, zs, 5.0), [True, True, False, True, False])
    with pytest.raises(InputError):
        srtm_filter_mask(z, zs, 0.0)


def test_reproject_points_and_refusals():
    pts = _city(spacing=10.0)
    back = reproject_points(reproject_points(pts, 32632, 25832), 25832, 32632)
    np.testing.assert_allclose(back, pts, atol=1e-6)
    with pytest.raises(InputError, match="vertical datum"):
        reproject_points(pts, pyproj.CRS("EPSG:25832+5783"), 32632)
    with pytest.raises(InputError, match="metres"):
        reproject_points(pts, 4326, 32632)


def test_perturbed_autzen_gives_back_offset():
    from saropt.io.las import read_points

    xyz, _, extra = read_points(shared_file("lidar", "autzen_trim.laz"))  # feet -> metres
    ground = extra["classification"] == 2
    tree = build_reference_tree(xyz)
    d0 = knn_plane_distances(xyz, tree=tree)
    for delta in (0.25, 1.0):
        moved = xyz.copy()
        moved[:, 2] += delta
        d1 = knn_plane_distances(moved, tree=tree)
        got = np.median(d1.distance[ground] - d0.distance[ground])
        assert abs(got - delta) < OFFSET_REL_TOL * delta
        got_z = np.median(d1.components[ground, 2] - d0.components[ground, 2])
        assert abs(got_z - delta) < OFFSET_REL_TOL * delta


def _cloudcompare_c2c(tmp_path, compared, reference, k=6):
    """CloudCompare's C2C distances with a local LS model of k neighbours (headless)."""
    origin = reference.mean(axis=0)  # CloudCompare keeps float32 coordinates
    np.savetxt(tmp_path / "compared.asc", compared - origin, fmt="%.4f")
    np.savetxt(tmp_path / "reference.asc", reference - origin, fmt="%.4f")
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    cmd = [CLOUDCOMPARE, "-SILENT", "-NO_TIMESTAMP", "-AUTO_SAVE", "OFF", "-C_EXPORT_FMT", "ASC",
           "-PREC", "6", "-O", "compared.asc", "-O", "reference.asc",
           "-C2C_DIST", "-MODEL", "LS", "KNN", str(k), "-SAVE_CLOUDS"]
    subprocess.run(cmd, cwd=tmp_path, env=env, check=True, capture_output=True, timeout=300)
    out = np.loadtxt(tmp_path / "compared_C2C_DIST.asc")
    np.testing.assert_allclose(out[:, :3], np.round(compared - origin, 4), atol=1e-4)
    return out[:, 3], np.round(compared - origin, 4), np.round(reference - origin, 4)


@pytest.mark.skipif(CLOUDCOMPARE is None, reason="CloudCompare not installed (Debian package cloudcompare)")
def test_cloudcompare_agreement_autzen(tmp_path):
    from saropt.io.las import read_points

    xyz, _, _ = read_points(shared_file("lidar", "autzen_trim.laz"))
    rng = np.random.default_rng(0)
    order = rng.permutation(len(xyz))
    ref, q = xyz[order[:80_000]], xyz[order[80_000:100_000]]
    cc, q_used, ref_used = _cloudcompare_c2c(tmp_path, q, ref)
    ours = knn_plane_distances(q_used, ref_used, cloudcompare=True).distance
    assert np.median(np.abs(ours - cc)) < CLOUDCOMPARE_MEDIAN_TOL_M
    assert abs(np.median(ours) - np.median(cc)) < CLOUDCOMPARE_MEDIAN_TOL_M
    assert np.percentile(np.abs(ours - cc), 99) < CLOUDCOMPARE_POINT_TOL_M


@pytest.mark.skipif(CLOUDCOMPARE is None, reason="CloudCompare not installed (Debian package cloudcompare)")
def test_cloudcompare_agreement_own_cloud(tmp_path):
    from saropt.io.las import read_points, write_points

    ref = _city()
    rng = np.random.default_rng(5)
    q = ref[rng.integers(0, len(ref), 20_000)] + rng.normal(0, [0.5, 0.5, 1.0], (20_000, 3))
    # through our own LAZ writer and reader, as the workflow does
    write_points(tmp_path / "points.laz", q, epsg=32632, extra={"cost": np.zeros(len(q), np.float32)})
    q, _, _ = read_points(tmp_path / "points.laz")
    cc, q_used, ref_used = _cloudcompare_c2c(tmp_path, q, ref)
    ours = knn_plane_distances(q_used, ref_used, cloudcompare=True).distance
    assert np.median(np.abs(ours - cc)) < CLOUDCOMPARE_MEDIAN_TOL_M
    assert abs(np.median(ours) - np.median(cc)) < CLOUDCOMPARE_MEDIAN_TOL_M


def test_numba_planes_match_lapack():
    from saropt.evaluation.api import fit_planes, fit_planes_fast

    rng = np.random.default_rng(8)
    nbr = rng.normal(size=(20_000, 6, 3)) * [5.0, 5.0, 0.3] + [300.0, 200.0, 50.0]
    c1, n1 = fit_planes_fast(nbr)
    c2, n2 = fit_planes(nbr)
    np.testing.assert_allclose(c1, c2, atol=1e-12)
    np.testing.assert_allclose(n1, n2, atol=1e-8)  # closed form vs LAPACK on well-posed sets
    # collinear neighbours: the normal is orthogonal to the line and points up
    u = np.array([0.6, 0.0, 0.8])
    line = rng.normal(size=(50, 6, 1)) * u
    _, n = fit_planes_fast(line)
    assert np.abs(n @ u).max() < 1e-9 and np.all(n[:, 2] >= 0)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)


def test_autzen_feet_reference_reprojected_to_utm():
    """A reference in a foot-based state plane CRS compared with a cloud in UTM 10N."""
    from saropt.io.las import read_points

    xyz, crs, _ = read_points(shared_file("lidar", "autzen_trim.laz"))  # metres, metre LCC
    with pytest.raises(InputError, match="metres"):
        reproject_points(xyz, read_points(shared_file("lidar", "autzen_trim.laz"),
                                          to_metres=False)[1], 32610)
    utm = reproject_points(xyz, crs, 32610)
    # Eugene, Oregon: UTM 10N easting ~ 490 km, northing ~ 4.88e6 m
    assert 480_000 < utm[:, 0].mean() < 500_000 and 4.87e6 < utm[:, 1].mean() < 4.89e6
    # conformal projections at 1 km scale: distances within a cloud change by < 0.1 %
    i, j = 0, len(xyz) - 1
    ratio = np.linalg.norm(utm[i, :2] - utm[j, :2]) / np.linalg.norm(xyz[i, :2] - xyz[j, :2])
    assert abs(ratio - 1.0) < 1e-3
    rng = np.random.default_rng(3)
    q = utm[rng.integers(0, len(utm), 5000)] + [0.0, 0.0, 0.5]
    d_utm = knn_plane_distances(q, utm).distance
    d_back = knn_plane_distances(reproject_points(q, 32610, crs), xyz).distance
    np.testing.assert_allclose(d_utm, d_back, atol=2e-3)  # scale-factor change at 1e-4
