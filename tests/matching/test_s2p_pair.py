"""Optical-optical validation of the epipolar-curve matcher on a real Pleiades pair
(../shared/data/stereo/s2p, from centreborelli/s2p's test data, RPCs in the GeoTIFFs):
heights matched in img_01 geometry against img_02 agree with s2p's own DSM of the pair
(expected_output/pair/dsm.tif, UTM 40S, 0.5 m, heights above the ellipsoid).

The matcher is written against SensorModel only; this is the same code as the SAR-optical
match with two RPC models."""

from __future__ import annotations

import warnings

import pytest

from saropt.matching.epipolar_volume import height_map_summary, match_epipolar
from saropt.matching.hierarchy import SGMParams
from saropt.tiling.layout import crop_rpc
from tests.conftest import SMALL_SGM, shared_file

pytestmark = pytest.mark.realdata

#: crop of img_01 inside s2p's ROI (x 150-850, y 150-850) [row0, row1, col0, col1]
WINDOW = (300, 620, 300, 620)
#: search centre and half-range [m]: the DSM spans about 2270-2375 m
BASE_HEIGHT_M, HALFRANGE_M = 2330.0, 70.0
#: agreement with s2p's DSM: median |dh| [m] (one height step is about 1.9 m here; s2p's
#: own DSM is gridded at 0.5 m from its matches), share within 2 m, share valid
MEDIAN_MAX_M = 1.0
WITHIN_2M_MIN = 0.85
VALID_MIN = 0.8


@pytest.fixture(scope="module")
def pair():
    from saropt.io.dem import read_dem
    from saropt.io.raster import read_raster

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a1, m1 = read_raster(shared_file("stereo", "s2p", "input_pair", "img_01.tif"))
        a2, m2 = read_raster(shared_file("stereo", "s2p", "input_pair", "img_02.tif"))
    dsm = read_dem(shared_file("stereo", "s2p", "expected_output", "pair", "dsm.tif"),
                   vertical_datum="ellipsoid")
    r0, r1, c0, c1 = WINDOW
    return a1[r0:r1, c0:c1], crop_rpc(m1["rpc"], WINDOW), a2, m2["rpc"], dsm


@pytest.mark.parametrize("cost,levels", [("census", 1), ("mi_census", 3)])
def test_pleiades_pair_against_s2p_dsm(pair, cost, levels):
    from saropt.io.dem import sample_dem

    ref, ref_rpc, other, other_rpc, dsm = pair
    m = match_epipolar(ref, other, ref_rpc, other_rpc, base_height=BASE_HEIGHT_M,
                       halfrange_m=HALFRANGE_M,
                       params=SGMParams(**{**SMALL_SGM, "cost": cost, "levels": levels}))
    s = height_map_summary(ref_rpc, m.height, m.valid, lambda lo, la: sample_dem(dsm, lo, la))
    print(f"s2p pair {cost}: {m.info()} {s}")
    assert m.grid.max_error_px < 0.05
    assert s["valid_fraction"] > VALID_MIN
    assert s["median_abs_height_error_m"] < MEDIAN_MAX_M
    assert s["within_2m"] > WITHIN_2M_MIN
