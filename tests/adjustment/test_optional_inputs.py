"""The adjustment of a real area without some optional inputs (issue 18 items 3-5): no
manual tie points (the automatic ones alone; too few: TiePointError naming the numbers, or
the vendor RPC with vendor_rpc_fallback), no check points (Table 4 "not measured"), no
LiDAR (height_source lidar resolved to the DEM)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from affine import Affine

from saropt.adjustment.pair import NOT_ADJUSTED_NOTE, adjust_pair
from saropt.errors import TiePointError
from saropt.io.dem import write_dem
from saropt.io.points import no_points, write_points
from saropt.io.rpc_readers import read_rpc
from tests.adjustment.conftest import CFG, H0, LAT0, LON0, TRUE_SHIFT, adjust_outputs
from tests.adjustment.conftest import AUTO_TARGET_PX

#: DEM posting of the flat test DEM [deg] (1 arc-second) and its half extent [posts]
ARCSEC = 1.0 / 3600.0
DEM_HALF_POSTS = 60


@pytest.fixture(scope="module")
def without(scene):  # noqa: F811 (the fixture imported above)
    """The scene's inputs with an empty tie and check point file and a flat ellipsoidal DEM
    in place of the LiDAR."""
    d, inputs = scene
    write_points(d / "none.csv", no_points())
    tr = Affine(ARCSEC, 0, LON0 - DEM_HALF_POSTS * ARCSEC, 0, -ARCSEC,
                LAT0 + DEM_HALF_POSTS * ARCSEC)
    write_dem(d / "dem.tif", np.full((2 * DEM_HALF_POSTS, 2 * DEM_HALF_POSTS), H0), tr,
              vertical_datum="ellipsoid")
    return d, dict(inputs, tie_points=d / "none.csv", check_points=d / "none.csv",
                   lidar=None, srtm=d / "dem.tif")


def test_automatic_tie_points_alone_no_check_points_no_lidar(without, tmp_path):
    _, inputs = without
    out = adjust_outputs(tmp_path)
    s = adjust_pair(inputs, out, CFG, {"mean_height_m": H0, "name": "auto_only"})
    assert all(p.exists() for p in out.values())
    assert s["estimate"] == "automatic tie points" and s["manual"] is None
    assert s["height_source"] == "srtm" and s["height_source_requested"] == "lidar"
    assert abs(s["bias_row_px"] - TRUE_SHIFT[0]) < AUTO_TARGET_PX
    assert abs(s["bias_col_px"] - TRUE_SHIFT[1]) < AUTO_TARGET_PX
    assert s["tie_points_used"] == s["auto_tie_points_used"] >= s["auto_tie_points_needed"]
    # no check points: Table 4 is a note, its figures absent, never made up
    assert s["check_points"] == 0 and s["check_rmse_after_m"] is None
    assert s["table4"] == "not measured (no check points)"
    assert out["table4"].read_text().splitlines() == ["adjustment",
                                                      "not measured (no check points)"]
    r0, c0 = read_rpc(inputs["optical"]).project(LON0, LAT0, H0)
    r1, c1 = read_rpc(out["rpc_json"]).project(LON0, LAT0, H0)
    assert abs((c1 - c0) - s["bias_col_px"]) < 1e-9


def test_check_points_without_lidar_take_dem_heights(scene, without, tmp_path):  # noqa: F811
    _, inputs = without
    s = adjust_pair(dict(inputs, check_points=scene[1]["check_points"]), adjust_outputs(tmp_path),
                    CFG, {"mean_height_m": H0})
    # the scene is flat at H0, so the DEM's heights are the truth: the bias is recovered
    assert s["check_height_source"] == "srtm" and s["check_points"] == 20
    assert s["check_rmse_after_m"] <= 0.5 * s["check_rmse_before_m"]


def test_too_few_automatic_tie_points_name_the_numbers(without, tmp_path):
    _, inputs = without
    cfg = dict(CFG, auto_min_score=50.0)  # no peak scores that high: no match at all
    out = adjust_outputs(tmp_path)
    with pytest.raises(TiePointError, match=r"'strict'.*products\.tie_points.*0 consistent.*"
                                            r"6 needed") as err:
        adjust_pair(inputs, out, cfg, {"mean_height_m": H0, "name": "strict"})
    assert (err.value.found, err.value.needed) == (0, 6)
    assert not any(p.exists() for p in out.values())
    # vendor_rpc_fallback: the vendor RPC, unadjusted, and Table 3 says so
    s = adjust_pair(inputs, out, dict(cfg, vendor_rpc_fallback=True), {"mean_height_m": H0})
    assert s["estimate"] == NOT_ADJUSTED_NOTE and s["bias_row_px"] is None
    written = json.loads(out["summary"].read_text())
    assert written["not_measured"] == {"table3": NOT_ADJUSTED_NOTE}
    vendor = read_rpc(inputs["optical"]).project(LON0, LAT0, H0)
    assert read_rpc(out["rpc_json"]).project(LON0, LAT0, H0) == pytest.approx(vendor)
