"""Terrain-independent RPC fitting (paper 2.1, 3.2, Table 2): real orbit, TSX-like, generic."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InputError, OutsideValidityError
from saropt.geodesy import SPEED_OF_LIGHT, geodetic_to_ecef
from saropt.rpcfit import fit_rpc, rpc00b_terms
from saropt.sensors.orbit import circular_orbit_states, to_seconds
from saropt.sensors.sar_synthetic import synthetic_model
from saropt.sensors.rpc import RPCModel
from tests.conftest import shared_file

S1_S3 = ("sar", "sentinel1",
         "S1A_S3_SLC__1SDV_20210401T152855_20210401T152914_037258_04638E_6001.SAFE",
         "annotation", "s1a-s3-slc-vh-20210401t152855-20210401t152914-037258-04638e-001.xml")

#: issue 3: on the real Sentinel-1 orbit, check-point residuals below 2e-4 px RMS ...
S1_CHECK_RMS_PX = 2e-4
#: ... and 1e-3 px max over the product's full height range
S1_CHECK_MAX_PX = 1e-3
#: paper Table 2: the smallest check-point STD it reports (2.4e-4 px); our TSX-like fit
#: must be at most that
PAPER_TABLE2_MIN_STD_PX = 2.4e-4
#: GDAL (rasterio RPCTransformer) with our RPC reproduces the ESA grid within this [px]
GDAL_GRID_TOL_PX = 0.01
#: the scene developer's requirement for the optical vendor RPC fitted to a pushbroom [px]
PUSHBROOM_TOL_PX = 0.01


@pytest.fixture(scope="module")
def s1_fit():
    from saropt.io.sentinel1 import read_s1_annotation

    model, meta = read_s1_annotation(shared_file(*S1_S3))
    rpc, report = fit_rpc(model, grid_size=15, layers=8)
    return model, meta, rpc, report


@pytest.mark.realdata
def test_s1_real_orbit_fit(s1_fit):
    model, _, rpc, report = s1_fit
    assert report.height_range == pytest.approx(model.height_range)  # 0 .. 1642 m
    assert report.check.n_points == 14 * 14 * 7
    for s in (report.check, report.vgcp):
        assert s.row_rmse_px < S1_CHECK_RMS_PX and s.col_rmse_px < S1_CHECK_RMS_PX
        assert s.row_max_px < S1_CHECK_MAX_PX and s.col_max_px < S1_CHECK_MAX_PX
    assert rpc.shape == model.shape


@pytest.mark.realdata
def test_gdal_reproduces_s1_grid_with_our_rpc(s1_fit, tmp_path):
    """An independent tool (GDAL's RPC transformer through rasterio) uses our RPC."""
    import json

    from rasterio.rpc import RPC
    from rasterio.transform import RPCTransformer

    from saropt.io.rpc_writers import write_rpc_json

    model, meta, rpc, _ = s1_fit
    path = write_rpc_json(tmp_path / "sar.rpc.json", rpc)
    d = json.loads(path.read_text())
    keys = ["HEIGHT_OFF", "HEIGHT_SCALE", "LAT_OFF", "LAT_SCALE", "LINE_DEN_COEFF",
            "LINE_NUM_COEFF", "LINE_OFF", "LINE_SCALE", "LONG_OFF", "LONG_SCALE",
            "SAMP_DEN_COEFF", "SAMP_NUM_COEFF", "SAMP_OFF", "SAMP_SCALE"]
    g = meta["geolocation_grid"]
    with RPCTransformer(RPC(**{k.lower(): d[k] for k in keys})) as tr:
        rows, cols = tr.rowcol(g["longitude"], g["latitude"], g["height"], op=lambda x: x)
    # GDAL counts pixel corners: its pixel = our (centre-based) col + 0.5
    rows, cols = np.asarray(rows) - 0.5, np.asarray(cols) - 0.5
    t = to_seconds(g["azimuth_time"], model.orbit.epoch)
    row_ref = model.row_of_time(t)
    col_ref = model.col_of_range(0.5 * SPEED_OF_LIGHT * g["slant_range_time"], t)
    assert np.abs(rows - row_ref).max() < GDAL_GRID_TOL_PX
    assert np.abs(cols - col_ref).max() < GDAL_GRID_TOL_PX


@pytest.mark.realdata
def test_iceye_real_xband_orbit_fit():
    """The real ICEYE X-band orbit: a spotlight like the paper's, fitted at Table 2 level."""
    from saropt.io.iceye import read_iceye_geotiff

    model, _meta = read_iceye_geotiff(shared_file(
        "sar", "iceye", "ICEYE_GRD_54549_20210427T215124_hollow_10x10pixels_fake_0.tif"))
    _, report = fit_rpc(model, grid_size=12, layers=6)  # the GCPs' 80-143 m heights
    assert report.check.row_std_px <= PAPER_TABLE2_MIN_STD_PX
    assert report.check.col_std_px <= PAPER_TABLE2_MIN_STD_PX
    assert max(report.check.row_max_px, report.check.col_max_px) < S1_CHECK_MAX_PX


@pytest.mark.realdata
def test_denominator_stays_away_from_poles():
    """With the interpolated (wiggly) ICEYE orbit, an unregularised fit puts a pole of the
    row denominator inside the cube (measured: check max 0.06-0.7 px); the guard raises the
    weight until Den >= DEN_MIN over the cube and the check points stay at 1e-3 px."""
    from saropt.io.iceye import read_iceye_geotiff
    from saropt.rpcfit import DEN_MIN

    model, _ = read_iceye_geotiff(shared_file(
        "sar", "iceye", "ICEYE_GRD_54549_20210427T215124_hollow_10x10pixels_fake_0.tif"),
        orbit_method="lagrange")
    rpc, report = fit_rpc(model, grid_size=12, layers=6, regularization=0.0)
    g = np.linspace(-1, 1, 9)
    terms = rpc00b_terms(*np.meshgrid(g, g, g))
    assert (terms @ rpc.line_den).min() >= DEN_MIN and (terms @ rpc.samp_den).min() >= DEN_MIN
    assert report.check.row_max_px < 5e-3


def tsx_spotlight():
    """Paper Table 1, Munich: TerraSAR-X spotlight, 22.99 deg off-nadir, 1 m spacing."""
    return synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=22.99, rows=6000, cols=5000,
                           line_interval=1.3e-4, range_pixel_spacing_m=1.0,
                           wavelength_m=SPEED_OF_LIGHT / 9.65e9)


@pytest.mark.parametrize("regularization", ["gcv", "lcurve", 0.0])
def test_tsx_spotlight_at_most_paper_table2(regularization):
    model = tsx_spotlight()
    # the workflow's default cube: mean height -200 m .. +1300 m
    _rpc, report = fit_rpc(model, height_range=(320.0, 1820.0), grid_size=12, layers=6,
                          regularization=regularization)
    for s in (report.vgcp, report.check):
        assert s.row_std_px <= PAPER_TABLE2_MIN_STD_PX
        assert s.col_std_px <= PAPER_TABLE2_MIN_STD_PX
    summary = report.summary()
    assert summary["check_max_px"] == max(report.check.row_max_px, report.check.col_max_px)
    assert {"vgcp_row_std_px", "vgcp_col_std_px", "check_row_std_px", "check_col_std_px",
            "check_max_px"} <= set(summary)
    assert [r["points"] for r in report.table_rows()] == ["vgcp", "check"]


def test_check_points_are_independent_of_the_grid():
    model = tsx_spotlight()
    _, rep_off = fit_rpc(model, height_range=(320.0, 1820.0), grid_size=6, layers=4)
    _, rep_rand = fit_rpc(model, height_range=(320.0, 1820.0), grid_size=6, layers=4,
                          check_offset=False, seed=1)
    assert rep_off.check.n_points == 5 * 5 * 3 == rep_rand.check.n_points
    assert rep_rand.check.row_std_px < PAPER_TABLE2_MIN_STD_PX


def test_height_outside_the_fitted_range_is_reported():
    model = tsx_spotlight()
    rpc, _ = fit_rpc(model, height_range=(320.0, 1820.0), grid_size=6, layers=4)
    assert rpc.height_range == (320.0, 1820.0)
    lon, lat = model.localize(3000.0, 2500.0, 1000.0)
    rpc.project(lon, lat, 1000.0)
    with pytest.raises(OutsideValidityError):
        rpc.project(lon, lat, 5000.0)


def test_term_order_matches_rpcmodel():
    """Our design-matrix columns are the terms RPCModel evaluates, in the same order."""
    rng = np.random.default_rng(0)
    L, P, H = rng.uniform(-1, 1, (3, 30))
    terms = rpc00b_terms(L, P, H)
    base = {"LINE_OFF": 0, "SAMP_OFF": 0, "LAT_OFF": 0, "LONG_OFF": 0, "HEIGHT_OFF": 0,
            "LINE_SCALE": 1, "SAMP_SCALE": 1, "LAT_SCALE": 1, "LONG_SCALE": 1,
            "HEIGHT_SCALE": 1, "LINE_DEN_COEFF": [1] + [0] * 19,
            "SAMP_DEN_COEFF": [1] + [0] * 19, "SAMP_NUM_COEFF": [1] + [0] * 19}
    for k in range(20):
        rpc = RPCModel.from_gdal({**base, "LINE_NUM_COEFF": np.eye(20)[k].tolist()})
        row, _ = rpc.project(L, P, H, check_validity=False)
        np.testing.assert_allclose(row, terms[:, k], atol=1e-14)


def _pushbroom():
    """A WorldView-2-like pushbroom looking 5 deg off nadir at Munich."""
    from saropt.sensors.pushbroom import PushbroomModel

    t = np.linspace(-5.0, 5.0, 21)
    pos, vel = circular_orbit_states(t, altitude_m=770e3, inclination_deg=97.8, raan_deg=-24.0,
                                     arg_latitude0_deg=130.0)
    pcoef = np.linalg.lstsq(np.vander(t, 4, increasing=True), pos, rcond=None)[0]
    s0, v0 = pos[10], vel[10]
    down = -s0 / np.linalg.norm(s0)
    x = v0 - (v0 @ down) * down
    x /= np.linalg.norm(x)
    # tilt the boresight 5 deg across track
    y0 = np.cross(down, x)
    z = np.cos(np.radians(5)) * down + np.sin(np.radians(5)) * y0
    x = x - (x @ z) * z
    x /= np.linalg.norm(x)
    r0 = np.column_stack([x, np.cross(z, x), z])
    return PushbroomModel(position_coeffs=pcoef, attitude_coeffs=np.zeros((2, 3)), r0=r0,
                          line_interval_s=0.5 / 7000.0, row0=1500.0, col0=1500.0,
                          ifov_rad=0.5 / 770e3, shape=(3000, 3000), height_range=(400., 900.))


def test_generic_over_sensor_models_pushbroom():
    model = _pushbroom()
    rpc, report = fit_rpc(model, grid_size=10, layers=5)
    assert report.check.row_max_px < PUSHBROOM_TOL_PX
    assert report.check.col_max_px < PUSHBROOM_TOL_PX
    # and the fitted RPC localizes like the rigorous model
    lon, lat = model.localize(1200.0, 2100.0, 650.0)
    lon2, lat2 = rpc.localize(1200.0, 2100.0, 650.0)
    e = np.subtract(geodetic_to_ecef(lon, lat, 650.0), geodetic_to_ecef(lon2, lat2, 650.0))
    assert np.linalg.norm(e) < 0.01 * 0.5  # 0.01 px of 0.5 m GSD


def test_bad_arguments():
    model = tsx_spotlight()
    with pytest.raises(InputError, match="height range"):
        fit_rpc(model, height_range=(500.0, 100.0))
    with pytest.raises(InputError, match="height range"):
        fit_rpc(model)  # the model has no height range of its own
    with pytest.raises(InputError, match="at least 4"):
        fit_rpc(model, height_range=(0.0, 100.0), layers=3)
    with pytest.raises(InputError, match="regularization"):
        fit_rpc(model, height_range=(0.0, 100.0), grid_size=5, layers=4,
                regularization="ridge")
    with pytest.raises(InputError, match="regularization"):
        fit_rpc(model, height_range=(0.0, 100.0), grid_size=5, layers=4, regularization=-1.0)


def test_fit_sar_rpc_files(tmp_path):
    import csv
    import json

    from saropt.io.rpc_readers import read_rpc
    from saropt.io.terrasarx import write_tsx_annotation
    from saropt.sensors.rpcfit_files import fit_sar_rpc_files

    model = tsx_spotlight()
    xml = tmp_path / "sar.xml"
    write_tsx_annotation(xml, model, {"scene_average_height_m": 520.0})
    out = {k: tmp_path / n for k, n in (("rpc_json", "sar.rpc.json"), ("rpb", "sar.RPB"),
                                         ("table2", "table2_rpc_fit.csv"),
                                         ("summary", "summary_part.json"))}
    cfg = {"grid_size": 8, "layers": 5, "height_min_m": -200.0, "height_max_m": 1300.0,
           "regularization": "gcv"}
    from saropt.io.raster import write_raster

    write_raster(tmp_path / "sar.tif", np.zeros(model.shape, np.uint8))  # the VRT's source
    out["vrt"] = tmp_path / "sar.vrt"
    fit_sar_rpc_files({"annotation": xml, "sar": tmp_path / "sar.tif"}, out, cfg=cfg,
                      area={"mean_height_m": 520.0})
    part = json.loads(out["summary"].read_text())["sar_rpc"]
    assert part["height_min_m"] == 320.0 and part["height_max_m"] == 1820.0
    assert part["check_max_px"] < PAPER_TABLE2_MIN_STD_PX
    rows = list(csv.DictReader(out["table2"].open()))
    assert [r["points"] for r in rows] == ["vgcp", "check"]
    assert float(rows[1]["row_std_px"]) == pytest.approx(part["check_row_std_px"], rel=1e-5)
    # both written RPCs are the same RPC and project like the rigorous model
    lon, lat = model.localize(100.0, 4000.0, 900.0)
    for path in (out["rpc_json"], out["rpb"], out["vrt"]):
        rpc = read_rpc(path)
        r, c = rpc.project(lon, lat, 900.0)
        assert r == pytest.approx(100.0, abs=1e-3) and c == pytest.approx(4000.0, abs=1e-3)


@pytest.mark.realdata
def test_validate_sar_rpc_files(tmp_path):
    import csv

    from saropt.sensors.validation import validate_sar_rpc_files
    from tests.conftest import REPO_ROOT

    cfg = {"grid_size": 10, "layers": 5, "regularization": "gcv"}
    cases = ["s1_stripmap", "iceye_grd"]
    rows = validate_sar_rpc_files(
        REPO_ROOT / "resources" / "validation",
        {"rpcs": [tmp_path / c / "sar.rpc.json" for c in cases],
         "rpbs": [tmp_path / c / "sar.RPB" for c in cases], "table": tmp_path / "table.csv"},
        cases=cases, cfg=cfg)
    assert [r["case"] for r in rows] == cases
    s1, ice = rows
    assert s1["n_reference_points"] == 945 and ice["n_reference_points"] == 810
    assert s1["model_line_max_abs"] < 0.01 and s1["model_sample_max_abs"] < 0.01
    assert s1["check_row_rmse_px"] < S1_CHECK_RMS_PX and s1["check_max_px"] < S1_CHECK_MAX_PX
    assert s1["rpc_vs_reference_line_max_abs"] < 0.01
    assert ice["model_line_max_abs"] < 0.01 and ice["model_sample_max_abs"] < 0.12
    assert len(list(csv.DictReader((tmp_path / "table.csv").open()))) == 2
    assert all((tmp_path / c / "sar.rpc.json").is_file() for c in cases)
    # every RPC JSON has its .RPB (issue 17): the same RPC
    from saropt.io.rpc_readers import read_rpc
    for c in cases:
        a, b = read_rpc(tmp_path / c / "sar.rpc.json"), read_rpc(tmp_path / c / "sar.RPB")
        lon, lat, h = a.lon_off, a.lat_off, a.height_off
        assert np.allclose(a.project(lon, lat, h), b.project(lon, lat, h), atol=1e-9)
