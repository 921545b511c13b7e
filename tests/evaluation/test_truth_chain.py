"""The reconstruction-evaluation chain on the tiny synthetic scene with perfect heights:
each SAR pixel at its true height (the ray's intersection with the truth DSM), localized
with the rigorous SAR model, compared with the scene's LiDAR, is within centimetres. Large
distances in a workflow run therefore come from matching, not from geometry or datum."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest

from saropt.config import load_area
from saropt.evaluation.api import distance_quantiles, knn_plane_distances
from saropt.io.dem import DEM, sample_dem
from saropt.reconstruction.points import points_from_height_map

from tests.conftest import REPO_ROOT

#: fixed-point iterations h <- DSM(localize(row, col, h)), damped by 1/2 [-]
FIXED_POINT_ITERATIONS = 30
#: a pixel whose height reproduces the DSM within this is on the surface [m]
CONVERGED_M = 0.05
#: measured median 0.014 m (LiDAR noise plus the DSM's 0.5 m posting); bound [m]
MEDIAN_TOL_M = 0.05
#: every 4th SAR pixel in each direction keeps the test fast [px]
STRIDE_PX = 4


@pytest.fixture(scope="module")
def scene():
    from saropt.scene.generate import generate_area

    area = load_area(REPO_ROOT / "config" / "areas" / "tiny.yaml",
                     REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml")
    return area, generate_area(area)


def test_true_heights_reconstruct_onto_the_lidar(scene):
    area, sc = scene
    grid = sc.city.grid
    dsm = DEM(sc.city.dsm.astype(np.float64), grid.transform, pyproj.CRS.from_epsg(grid.epsg))
    sar = sc.sar_model
    r, c = np.mgrid[0:sar.shape[0]:STRIDE_PX, 0:sar.shape[1]:STRIDE_PX].astype(np.float64)
    h = np.full(r.shape, float(area["mean_height_m"]))
    for _ in range(FIXED_POINT_ITERATIONS):
        lon, lat = sar.localize(r, c, h)
        surface = sample_dem(dsm, lon, lat)
        h = np.where(np.isfinite(surface), 0.5 * (h + surface), h)
    lon, lat = sar.localize(r, c, h)
    on_surface = np.abs(sample_dem(dsm, lon, lat) - h) < CONVERGED_M
    assert on_surface.mean() > 0.5  # layover and shadow edges do not converge
    height = np.full(sar.shape, np.nan)
    height[r.astype(int), c.astype(int)] = np.where(on_surface, h, np.nan)
    cloud = points_from_height_map(sar, height, epsg=grid.epsg)
    assert len(cloud.xyz) == int(on_surface.sum())
    q = distance_quantiles(knn_plane_distances(cloud.xyz, sc.lidar_xyz).distance)
    assert q["q50"] < MEDIAN_TOL_M
