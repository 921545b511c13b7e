"""saropt.reconstruction.points: height map -> UTM points (extra dims), two-ray check, DSM gridding."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError
from saropt.geodesy import lonlat_to_utm
from saropt.reconstruction.points import (
    COST_IDS,
    grid_dsm,
    grid_dsm_loop,
    height_consistency,
    points_from_height_map,
    two_ray_check,
)
from saropt.sensors.base import SensorModel

#: metres per degree of latitude near 48 deg N, for the toy cameras (exactness not needed)
M_PER_DEG_LAT = 111_200.0
#: localize(project(p)) of the toy cameras is exact up to rounding [px]
ROUND_TRIP_TOL_PX = 1e-6
#: the triangulation stops on steps below 1e-5 m; its answer is the SAR point to that [m]
TWO_RAY_TOL_M = 1e-3


class TiltedCamera(SensorModel):
    """A toy affine sensor: row/col linear in local east/north and height.

    col = (east + h * tan_e) / gsd + c0 ; row = -(north + h * tan_n) / gsd + r0
    (a SAR-like layover is tan_e < 0; an optical off-nadir view any tan).
    """

    def __init__(self, lon0, lat0, *, gsd=1.0, tan_e=0.0, tan_n=0.0, shape=(200, 200)):
        self.lon0, self.lat0, self.gsd, self.tan_e, self.tan_n = lon0, lat0, gsd, tan_e, tan_n
        self.k_lon = M_PER_DEG_LAT * np.cos(np.radians(lat0))
        self.shape = shape
        self.height_range = (0.0, 1000.0)
        self.r0, self.c0 = shape[0] / 2, shape[1] / 2

    def project(self, lon, lat, h):
        e = (np.asarray(lon) - self.lon0) * self.k_lon
        n = (np.asarray(lat) - self.lat0) * M_PER_DEG_LAT
        h = np.asarray(h, dtype=np.float64)
        return (-(n + h * self.tan_n) / self.gsd + self.r0, (e + h * self.tan_e) / self.gsd + self.c0)

    def localize(self, row, col, h):
        h = np.asarray(h, dtype=np.float64)
        n = -(np.asarray(row) - self.r0) * self.gsd - h * self.tan_n
        e = (np.asarray(col) - self.c0) * self.gsd - h * self.tan_e
        return e / self.k_lon + self.lon0, n / M_PER_DEG_LAT + self.lat0


LON0, LAT0 = 11.57, 48.14  # Munich, UTM 32N


def _scene():
    sar = TiltedCamera(LON0, LAT0, tan_e=-2.36)  # ~23 deg off-nadir SAR: layover 1/tan
    opt = TiltedCamera(LON0, LAT0, tan_e=0.09, tan_n=0.02)
    rows, cols = sar.shape
    r, c = np.mgrid[0:rows, 0:cols]
    height = 520.0 + 0.05 * c + 15.0 * ((r > 50) & (r < 90) & (c > 60) & (c < 120))
    valid = np.ones(sar.shape, bool)
    valid[:10] = False
    height[150, 150] = np.nan
    return sar, opt, height, valid


def test_points_from_height_map_localizes_each_valid_pixel():
    sar, _, height, valid = _scene()
    cloud = points_from_height_map(sar, height, valid, cost="census")
    assert cloud.epsg == 32632
    n_valid = int((valid & np.isfinite(height)).sum())
    assert len(cloud.xyz) == n_valid
    r, c = cloud.extra["sar_row"], cloud.extra["sar_col"]
    assert r.dtype == np.int32 and not np.any(r < 10)
    np.testing.assert_array_equal(cloud.xyz[:, 2], height[r, c])
    # each point projects back to its source pixel at its height
    pr, pc = sar.project(cloud.lonlat[:, 0], cloud.lonlat[:, 1], cloud.xyz[:, 2])
    np.testing.assert_allclose(pr, r, atol=ROUND_TRIP_TOL_PX)
    np.testing.assert_allclose(pc, c, atol=ROUND_TRIP_TOL_PX)
    e, n = lonlat_to_utm(cloud.lonlat[:, 0], cloud.lonlat[:, 1], 32632)
    np.testing.assert_allclose(cloud.xyz[:, :2], np.column_stack([e, n]), atol=1e-6)
    assert np.all(cloud.extra["cost_id"] == COST_IDS["census"])
    assert cloud.extra["quality"].dtype == np.float32


def test_two_ray_check_agrees_with_sar_localization():
    sar, opt, height, valid = _scene()
    cloud = points_from_height_map(sar, height, valid, cost="mi")
    out = two_ray_check(sar, opt, cloud, max_points=500, tolerance_m=0.01)
    assert out["checked"] == 500 and out["failed"] == 0
    assert out["max_m"] < TWO_RAY_TOL_M and out["over_tolerance"] == 0


def test_height_consistency_flags_an_isolated_spike():
    h = np.full((7, 7), 10.0)
    h[3, 3] = 25.0
    valid = np.ones_like(h, bool)
    valid[0, 0] = False
    q = height_consistency(h, valid)
    assert q[3, 3] == 15.0  # |25 - median of eight 10s and itself|
    assert np.isnan(q[0, 0]) and np.nanmax(np.delete(q.ravel(), 24)) == 0.0


def test_bad_inputs():
    sar, _, height, valid = _scene()
    with pytest.raises(InputError, match="no valid pixel"):
        points_from_height_map(sar, height, np.zeros_like(valid))
    with pytest.raises(InputError, match="shape"):
        points_from_height_map(sar, height, valid[:5])
    with pytest.raises(InputError, match="unknown cost"):
        points_from_height_map(sar, height, valid, cost="sad")
    with pytest.raises(InputError, match="non-empty"):
        grid_dsm(np.zeros((0, 3)), 1.0)


@pytest.mark.parametrize("statistic", ["median", "max", "mean"])
def test_grid_dsm_matches_per_cell_reference(statistic):
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(690000.3, 690030.3, 4000),
                           rng.uniform(5334000.2, 5334020.2, 4000), rng.normal(500, 3, 4000)])
    dsm, tr = grid_dsm(pts, 1.0, statistic=statistic)
    assert tr[0] == 690000.0 and tr[3] == 5334021.0 and tr[1] == 1.0 and tr[5] == -1.0
    if statistic == "median":
        ref = grid_dsm_loop(pts, 1.0, (tr[0], tr[3]), dsm.shape)
        np.testing.assert_array_equal(np.isnan(dsm), np.isnan(ref))
        np.testing.assert_allclose(dsm, ref, atol=1e-12)
    # every point is inside the grid and within its cell's range of heights
    col = np.floor((pts[:, 0] - tr[0]) / tr[1]).astype(int)
    row = np.floor((tr[3] - pts[:, 1]) / -tr[5]).astype(int)
    assert np.all(np.isfinite(dsm[row, col]))
    if statistic == "max":
        assert np.all(pts[:, 2] <= dsm[row, col])


def test_compare_dsms_by_hand():
    from saropt.reconstruction.points import compare_dsms

    ref = np.array([[1.0, 2.0, np.nan], [4.0, 5.0, 6.0]])
    ours = np.array([[1.5, 1.0, 3.0], [np.nan, 5.0, 8.0]])
    out = compare_dsms(ours, ref)  # differences 0.5, -1, 0, 2 -> median 0.25
    assert out["cells_valid_both"] == 4 and out["cells_valid_reference"] == 5
    assert out["median_abs_diff_m"] == 0.75 and out["median_diff_m"] == 0.25
    # |d - 0.25| = 0.25, 1.25, 0.25, 1.75 -> median 0.75
    assert out["nmad_m"] == pytest.approx(1.4826 * 0.75)
    assert out["share_valid_both"] == 0.8
    with pytest.raises(InputError, match="shapes"):
        compare_dsms(ours[:1], ref)


def test_pixels_the_sar_model_refuses_are_dropped():
    from saropt.errors import OutsideValidityError

    class Picky(TiltedCamera):
        """Refuses heights above 530 m, as an RPC refuses heights beyond its box."""

        def localize(self, row, col, h):
            bad = np.flatnonzero(np.asarray(h) > 530.0)
            if bad.size:
                raise OutsideValidityError("height beyond the box", bad)
            return super().localize(row, col, h)

    sar = Picky(LON0, LAT0, tan_e=-2.36)
    height = np.full((20, 30), 520.0)
    height[3, 4] = 900.0
    height[7, 8] = 531.0
    cloud = points_from_height_map(sar, height)
    assert len(cloud.xyz) == 20 * 30 - 2
    pairs = set(zip(cloud.extra["sar_row"].tolist(), cloud.extra["sar_col"].tolist()))
    assert (3, 4) not in pairs and (7, 8) not in pairs and (3, 5) in pairs


def test_offset_of_a_crop_gives_the_same_points():
    sar, _, height, valid = _scene()
    full = points_from_height_map(sar, height, valid)
    crop = points_from_height_map(sar, height[40:100, 30:90], valid[40:100, 30:90],
                                  offset=(40, 30), epsg=full.epsg)
    sel = ((full.extra["sar_row"] >= 40) & (full.extra["sar_row"] < 100)
           & (full.extra["sar_col"] >= 30) & (full.extra["sar_col"] < 90))
    np.testing.assert_array_equal(crop.extra["sar_row"], full.extra["sar_row"][sel])
    np.testing.assert_allclose(crop.xyz, full.xyz[sel], atol=1e-9)
