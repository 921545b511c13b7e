"""Optical-optical RPC stereo around the matcher and the s2p Pleiades validation (issue 7).

Synthetic layer: an affine "pushbroom" camera in UTM with known parallax, where heights,
epipolar directions and grids have closed forms. Real layer: s2p's Pleiades pair and DSM in
../shared/data (read in place, skipped when absent).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import REPO_ROOT, SCRIPTS, load_script, shared_file, snakemake_like

from saropt.errors import InputError
from saropt.geodesy import lonlat_to_utm, utm_to_lonlat
from saropt.sensors.base import SensorModel
from saropt.stereo import sparse
from saropt.stereo.grid import dsm_to_height_map, height_map_to_dsm
from saropt.stereo.case_files import case_files, validate_s2p_case_files
from saropt.stereo.validation import compare_with_target, roi_window

EPSG = 32740  # UTM 40S, the s2p pair's zone
E0, N0 = 359_700.0, 7_652_000.0  # top-left of the synthetic cameras' image [m]
GSD_M = 0.5
#: closed-form geometry: interpolation of a linear field is exact up to float rounding [m]
EXACT_M = 1e-3
#: round trip DSM -> sensor heights -> DSM on real rough terrain: two bilinear
#: interpolations of a 0.5 m grid (measured median 0.0 m, see the test) [m]
ROUND_TRIP_MEDIAN_M = 0.05
#: localization at the matched height vs two-ray intersection: both invert the same RPCs
#: (measured max 6e-9 m) [m]
TWO_RAY_M = 1e-3


class AffineCamera(SensorModel):
    """row = (N0 - n) / gsd + kr * h, col = (e - E0) / gsd + kc * h (UTM 40S), exact inverse."""

    def __init__(self, kr: float, kc: float, shape=(200, 200), dr: float = 0.0, dc: float = 0.0):
        self.kr, self.kc, self.dr, self.dc = kr, kc, dr, dc
        self.shape = shape
        self.height_range = (0.0, 200.0)

    def project(self, lon, lat, h, **_):
        e, n = lonlat_to_utm(lon, lat, EPSG)
        h = np.asarray(h, float)
        return ((N0 - n) / GSD_M + self.kr * h + self.dr, (e - E0) / GSD_M + self.kc * h + self.dc)

    def localize(self, row, col, h, **_):
        h = np.asarray(h, float)
        n = N0 - (np.asarray(row, float) - self.dr - self.kr * h) * GSD_M
        e = E0 + (np.asarray(col, float) - self.dc - self.kc * h) * GSD_M
        return utm_to_lonlat(e, n, EPSG)


#: plane z = A + BX * (e - E0) + BY * (N0 - n) [m]
A_M, BX, BY = 100.0, 0.3, -0.1


def plane(e, n):
    return A_M + BX * (np.asarray(e) - E0) + BY * (N0 - np.asarray(n))


def plane_height_map(cam: AffineCamera, shape):
    """Closed form: h = A + BX (col - kc h) g + BY (row - kr h) g, solved for h."""
    r, c = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    return (A_M + BX * c * GSD_M + BY * r * GSD_M) / (1 + BX * cam.kc * GSD_M + BY * cam.kr * GSD_M)


GRID = (E0 - 10.0, GSD_M, 0.0, N0 + 10.0, 0.0, -GSD_M)  # a 0.5 m grid over the image
GRID_SHAPE = (240, 240)


def grid_centres():
    rr, cc = np.mgrid[0:GRID_SHAPE[0], 0:GRID_SHAPE[1]]
    return GRID[0] + (cc + 0.5) * GSD_M, GRID[3] - (rr + 0.5) * GSD_M


# ------------------------------------------------------------------ ROI and comparison


def test_roi_window_is_s2p_x_col_y_row():
    assert roi_window({"x": 150, "y": 100, "w": 700, "h": 600}, (1024, 1024)) == (100, 700, 150, 850)


@pytest.mark.parametrize("roi, field", [({"x": 0, "y": 0, "w": 10}, "roi.h"),
                                        ({"x": -1, "y": 0, "w": 10, "h": 10}, "roi.x"),
                                        ({"x": 0, "y": 0, "w": 0, "h": 10}, "roi.w"),
                                        ({"x": 0.5, "y": 0, "w": 10, "h": 10}, "roi.x"),
                                        ({"x": 1000, "y": 0, "w": 100, "h": 10}, "roi")])
def test_roi_window_refuses_bad_roi(roi, field):
    with pytest.raises(InputError) as exc:
        roi_window(roi, (1024, 1024))
    assert exc.value.field == field


def test_comparison_metrics_on_known_differences():
    rng = np.random.default_rng(7)
    ref = 2300.0 + rng.normal(0, 20, (40, 50))
    # differences -1, 0.2, 0.2, 0.4 repeated: |d| sorted 0.2, 0.2, 0.4, 1 -> median 0.3;
    # median d = 0.2, |d - 0.2| = 1.2, 0, 0, 0.2 -> median 0.1 -> NMAD 1.4826 * 0.1
    d = np.resize([-1.0, 0.2, 0.2, 0.4], ref.size).reshape(ref.shape)
    out = compare_with_target(ref + d, ref)
    assert out["median_abs_diff_m"] == pytest.approx(0.3)
    assert out["median_diff_m"] == pytest.approx(0.2)
    assert out["nmad_m"] == pytest.approx(1.4826 * 0.1)
    assert out["cells_valid"] == out["cells_valid_reference"] == out["cells_valid_both"] == ref.size
    assert out["target"]["met"]


def test_comparison_of_a_dsm_with_itself_and_shifted_copies():
    rng = np.random.default_rng(8)
    ref = 2300.0 + rng.normal(0, 20, (30, 30))
    ref[:3] = np.nan
    same = compare_with_target(ref, ref)
    assert same["median_abs_diff_m"] == 0.0 and same["nmad_m"] == 0.0
    assert same["share_valid_both"] == 1.0 and same["target"]["met"]
    up = compare_with_target(ref + 0.7, ref)
    assert up["median_abs_diff_m"] == pytest.approx(0.7) and up["nmad_m"] == pytest.approx(0.0)
    assert not up["target"]["met_accuracy"] and up["target"]["met_coverage"]
    sparse_ours = ref.copy()
    sparse_ours[3:6] = np.nan  # fewer valid cells than the reference
    cov = compare_with_target(sparse_ours, ref)
    assert cov["cells_valid"] == cov["cells_valid_reference"] - 3 * 30
    assert cov["target"]["met_accuracy"] and not cov["target"]["met_coverage"]
    assert not cov["target"]["met"]


# ------------------------------------------------------------------ gridding


def test_height_map_to_dsm_reproduces_a_plane_through_an_oblique_view():
    cam = AffineCamera(kr=0.2, kc=0.05)
    hmap = plane_height_map(cam, cam.shape)
    dsm = height_map_to_dsm(cam, hmap, GRID, GRID_SHAPE, EPSG)
    e, n = grid_centres()
    truth = plane(e, n)
    # cells whose surface point the camera sees: project the true point
    r, c = cam.project(*utm_to_lonlat(e, n, EPSG), truth)
    seen = (r >= 0) & (r <= cam.shape[0] - 1) & (c >= 0) & (c <= cam.shape[1] - 1)
    assert np.isfinite(dsm[seen]).all()
    assert np.nanmax(np.abs(dsm - truth)) < EXACT_M
    # outside the image (beyond one pixel: the bilinear half-weight rule) nothing is made up
    far = (r < -1) | (r > cam.shape[0]) | (c < -1) | (c > cam.shape[1])
    assert far.any() and np.isnan(dsm[far]).all()


def test_height_map_gaps_stay_gaps_and_offset_selects_the_crop():
    cam = AffineCamera(kr=0.2, kc=0.05)
    full = plane_height_map(cam, cam.shape)
    crop = full[20:180, 30:170].copy()
    crop[60:90, 50:80] = np.nan
    dsm = height_map_to_dsm(cam, crop, GRID, GRID_SHAPE, EPSG, offset=(20, 30))
    e, n = grid_centres()
    truth = plane(e, n)
    r, c = cam.project(*utm_to_lonlat(e, n, EPSG), truth)
    near_gap = (r > 20 + 58) & (r < 20 + 91) & (c > 30 + 48) & (c < 30 + 81)
    assert np.nanmax(np.abs(dsm - truth)[~near_gap]) < EXACT_M
    # within a pixel of the gap: the mean of the valid corners, off by less than the
    # plane's change over one pixel
    one_pixel_m = (abs(BX) + abs(BY)) * GSD_M
    assert np.nanmax(np.abs(dsm - truth)[near_gap]) < one_pixel_m
    in_gap = (r > 20 + 62) & (r < 20 + 88) & (c > 30 + 52) & (c < 30 + 78)
    assert in_gap.sum() > 100 and np.isnan(dsm[in_gap]).all()
    in_crop = (r >= 21) & (r <= 178) & (c >= 31) & (c <= 168) & ~(
        (r > 20 + 58) & (r < 20 + 92) & (c > 30 + 48) & (c < 30 + 82))
    assert np.isfinite(dsm[in_crop]).all()


def test_dsm_to_height_map_is_the_rays_meeting_the_dsm():
    cam = AffineCamera(kr=0.2, kc=0.05)
    e, n = grid_centres()
    rows, cols = np.mgrid[10:190:7, 10:190:7]
    h = dsm_to_height_map(cam, plane(e, n), GRID, EPSG, rows, cols)
    assert h.shape == rows.shape
    assert np.max(np.abs(h - plane_height_map(cam, cam.shape)[rows, cols])) < EXACT_M


def test_gridding_refuses_empty_maps():
    cam = AffineCamera(kr=0.2, kc=0.05)
    with pytest.raises(InputError):
        height_map_to_dsm(cam, np.full((5, 5), np.nan), GRID, GRID_SHAPE, EPSG)
    with pytest.raises(InputError):
        dsm_to_height_map(cam, np.full((5, 5), np.nan), GRID, EPSG, [1.0], [1.0])


# ------------------------------------------------------------------ sparse stage


def test_pointing_shift_removes_only_the_cross_curve_offset():
    ref = AffineCamera(kr=0.05, kc=0.0)
    sec = AffineCamera(kr=-0.45, kc=0.1)
    rng = np.random.default_rng(3)
    rc = rng.uniform(10, 190, (300, 2))
    h_true = rng.uniform(40, 160, 300)
    lon, lat = ref.localize(rc[:, 0], rc[:, 1], h_true)
    q = np.stack(sec.project(lon, lat, h_true), axis=1)
    _, t = sparse.epipolar_geometry(ref, sec, rc[:1], 100.0)
    normal = np.array([-t[0, 1], t[0, 0]])
    cross, along = 0.6, 0.4  # injected pointing error [px]
    drow, dcol, offsets = sparse.relative_pointing_shift(
        ref, sec, rc, q + cross * normal + along * t[0], 100.0)
    assert np.allclose([drow, dcol], cross * normal, atol=1e-6)
    assert np.allclose(offsets, cross, atol=1e-6)
    # after the correction (no along-curve error injected) the heights are the truth
    fixed = AffineCamera(sec.kr, sec.kc, dr=drow, dc=dcol)
    h_lo, h_hi, info = sparse.height_range_from_matches(ref, fixed, rc, q + cross * normal,
                                                        h0=100.0, margin_m=5.0)
    assert info["inliers"] == 300 and info["median_residual_px"] < 1e-6
    assert h_lo <= h_true.min() and h_hi >= h_true.max()
    assert h_lo >= h_true.min() - 5.0 - 1.0 and h_hi <= h_true.max() + 5.0 + 1.0


def test_sparse_matches_find_a_known_translation():
    rng = np.random.default_rng(11)
    from scipy.ndimage import gaussian_filter

    big = gaussian_filter(rng.normal(0, 1, (260, 260)), 2.0) * 1000 + 5000
    ref_img, sec_img = big[10:210, 20:220], big[13:213, 15:215]  # sec = ref moved by (-3, +5)
    a, b = sparse.sparse_matches(ref_img, sec_img)
    assert len(a) > 50
    d = a - b
    assert np.allclose(np.median(d, axis=0), [3.0, -5.0], atol=0.05)


def test_too_few_matches_are_refused():
    ref = AffineCamera(kr=0.05, kc=0.0)
    with pytest.raises(InputError, match="at least 3"):
        sparse.relative_pointing_shift(ref, ref, np.zeros((2, 2)), np.zeros((2, 2)), 0.0)


# ------------------------------------------------------------------ real data (s2p pair)


def _s2p(*parts):
    return shared_file("stereo", "s2p", *parts)


@pytest.fixture(scope="module")
def s2p_pair():
    from saropt.io.raster import read_raster

    cfg = json.loads(_s2p("input_pair", "config.json").read_text())
    ref_img, ref_meta = read_raster(_s2p("input_pair", "img_01.tif"),
                                    window=roi_window(cfg["roi"], (1024, 1024)))
    dsm, dsm_meta = read_raster(_s2p("expected_output", "pair", "dsm.tif"))
    return ref_img, ref_meta, dsm, dsm_meta


def test_s2p_dsm_round_trip_through_the_reference_view(s2p_pair):
    """s2p's DSM seen from img_01 (ray / DSM intersection), gridded back onto its own grid:
    itself, and a copy raised by 1 m gives back 1 m."""
    _, ref_meta, dsm, dsm_meta = s2p_pair
    rpc, transform = ref_meta["rpc"], dsm_meta["transform"]
    r0, c0, size = 275, 275, 150  # a block in the middle of the ROI crop
    rows, cols = np.mgrid[r0:r0 + size, c0:c0 + size]
    epsg = dsm_meta["crs"].to_epsg()
    for lift in (0.0, 1.0):
        hmap = dsm_to_height_map(rpc, dsm + lift, transform, epsg, rows, cols)
        assert np.isfinite(hmap).mean() > 0.9
        back = height_map_to_dsm(rpc, hmap, transform, dsm.shape, epsg, offset=(r0, c0))
        out = compare_with_target(back, dsm)
        assert out["cells_valid_both"] > 0.8 * size * size
        assert abs(out["median_diff_m"] - lift) < ROUND_TRIP_MEDIAN_M
        assert abs(out["median_abs_diff_m"] - lift) < ROUND_TRIP_MEDIAN_M


def _config():
    from saropt.config import load_yaml, validate_config

    return validate_config(load_yaml(REPO_ROOT / "config" / "config.yaml"),
                           REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml")


def test_script_says_plainly_when_the_data_is_absent(tmp_path):
    cfg = _config()
    out = tmp_path / "comparison.json"
    # the rule script's own plumbing: params and output onto the library entry point
    sm = snakemake_like(input={}, output={"comparison": out},
                        params={"data_dir": tmp_path / "nowhere", "cfg": cfg["validation"],
                                "matching": cfg["matching"]},
                        log=[tmp_path / "log"], wildcards={"case": "pair"}, threads=1)
    load_script(SCRIPTS / "validate_s2p_case.py").main(sm)
    got = json.loads(out.read_text())
    assert got["status"] == "data_absent" and "nowhere" in got["message"]


def test_script_names_a_missing_pair_file(tmp_path):
    (tmp_path / "input_pair").mkdir()
    with pytest.raises(InputError, match="config.json"):
        case_files(tmp_path, "pair")


def test_s2p_pair_meets_the_issue_target(shared_data, tmp_path):
    """The whole rule on the real pair: median |ours - s2p| < 0.5 m over at least as many
    cells as s2p's DSM has valid (issue 7)."""
    _s2p("input_pair", "img_02.tif")
    cfg = _config()
    out = tmp_path / "comparison.json"
    written = validate_s2p_case_files(
        str(Path(shared_data) / "stereo" / "s2p"), "pair",
        {"comparison": out, "dsm": tmp_path / "dsm.tif", "pairs": tmp_path / "pairs",
         "figure": tmp_path / "dsm_difference.png"},
        matching_cfg=cfg["matching"], validation_cfg=cfg["validation"])
    got = json.loads(out.read_text())
    assert got["status"] == written["status"]
    assert got["status"] == "compared"
    cmp_ = got["comparison"]
    assert cmp_["target"]["met"], cmp_
    assert cmp_["median_abs_diff_m"] < 0.5
    assert cmp_["cells_valid"] >= cmp_["cells_valid_reference"]
    assert got["grid"]["shape"] == [739, 721] and got["grid"]["epsg"] == 32740
    # the reconstruction path agrees: points at their heights meet the two rays
    assert got["two_ray_check"]["failed"] == 0
    assert got["two_ray_check"]["max_m"] < TWO_RAY_M
    assert got["point_binning_comparison"]["median_abs_diff_m"] < 0.5


#: epipolar-curve matching vs the rectified cross-check on the same crop, median |dh|:
#: two resamplings (bilinear along the curve, cubic rotation) and their own subpixel
#: refinements; measured 0.26 m, about 0.13 of a 1.9 m height step [m]
METHODS_AGREE_M = 0.4


@pytest.mark.slow  # about 12 s on 2 idle cores, several times that on a loaded machine
def test_epipolar_matching_and_rectified_cross_check_agree(s2p_pair):
    from saropt.io.raster import read_raster
    from saropt.matching.hierarchy import SGMParams
    from saropt.stereo.validation import dsm_of_pair

    ref_img, ref_meta, dsm, dsm_meta = s2p_pair
    sec_img, sec_meta = read_raster(_s2p("input_pair", "img_02.tif"))
    crop = (slice(200, 450), slice(200, 450))  # 250 x 250 in the middle of the ROI
    ref_rpc = ref_meta["rpc"].shifted(-200, -200)
    params = SGMParams(cost="census", paths=8, census_window=(7, 9), p1=0.5, p2=3.0,
                       lr_threshold_px=1.5)
    heights, reports = {}, {}
    for method in ("epipolar", "rectified"):
        pair = dsm_of_pair(
            ref_img[crop], sec_img, ref_rpc, sec_meta["rpc"], transform=dsm_meta["transform"],
            shape=dsm.shape, epsg=dsm_meta["crs"].to_epsg(), params=params, method=method)
        heights[method], reports[method] = pair.height, pair.report
        assert reports[method]["height_map_valid_share"] > 0.9
    d = heights["epipolar"] - heights["rectified"]
    assert np.isfinite(d).mean() > 0.9
    assert np.nanmedian(np.abs(d)) < METHODS_AGREE_M
    # the rectification's one approximation, a constant epipolar direction, is negligible
    assert reports["rectified"]["matching"]["direction_spread_px"] < 0.01
    # the crop sees img_02's relative pointing error too (0.74 px on the whole ROI)
    assert abs(reports["epipolar"]["pointing"]["median_cross_offset_px"]) > 0.3
