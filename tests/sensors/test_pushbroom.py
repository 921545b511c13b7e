"""Pushbroom model (paper Eq. 8) and the synthetic WorldView-2 geometry of Table 1."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.scene.acquisition import build_pushbroom_model
from saropt.scene.geometry import look_angles
from saropt.sensors.pushbroom import PushbroomModel

#: round trip localize(project(p)) [px]: Newton converges to 1e-9 s, i.e. far below this
ROUND_TRIP_TOL_PX = 1e-6
#: the issue's requirement on the vendor RPC fitted to the pushbroom model [px]
RPC_FIT_TOL_PX = 0.01
#: placement of the satellite: off-nadir and look azimuth as asked [deg]
ANGLE_TOL_DEG = 1e-6

MUNICH = (11.56, 48.14, 570.0)
OPT = {"off_nadir_deg": 5.2, "look_azimuth_deg": 100.0, "pass": "descending",
       "altitude_m": 770e3, "gsd_m": 0.5, "aim_offset_m": [0.0, 0.0],
       "attitude_drift_urad_s": [3.0, -2.0, 1.0]}


@pytest.fixture(scope="module")
def munich_camera() -> PushbroomModel:
    return build_pushbroom_model(*MUNICH, OPT, (801, 1201), (540.0, 660.0))


def test_centre_pixel_sees_the_aim_point_at_the_requested_angles(munich_camera):
    r, c = munich_camera.project(MUNICH[0], MUNICH[1], MUNICH[2])
    assert r == pytest.approx(400.0, abs=ROUND_TRIP_TOL_PX)
    assert c == pytest.approx(600.0, abs=ROUND_TRIP_TOL_PX)
    off, az, _ = look_angles(munich_camera.position(0.0), *MUNICH)
    assert off == pytest.approx(5.2, abs=ANGLE_TOL_DEG)
    assert az == pytest.approx(100.0, abs=ANGLE_TOL_DEG)
    # ~770 km altitude: slant range a little more than the altitude
    s = munich_camera.position(0.0)
    assert 7.7e5 < np.linalg.norm(s) - 6.36e6 < 7.9e5


def test_round_trip_scalar_and_array(munich_camera):
    rng = np.random.default_rng(1)
    row = rng.uniform(0, 800, 50)
    col = rng.uniform(0, 1200, 50)
    h = rng.uniform(400, 1800, 50)
    lon, lat = munich_camera.localize(row, col, h)
    r2, c2 = munich_camera.project(lon, lat, h)
    assert np.max(np.abs(r2 - row)) < ROUND_TRIP_TOL_PX
    assert np.max(np.abs(c2 - col)) < ROUND_TRIP_TOL_PX
    lo, la = munich_camera.localize(10.0, 20.0, 600.0)
    assert np.ndim(lo) == 0
    rs, cs = munich_camera.project(lo, la, 600.0)
    assert float(rs) == pytest.approx(10.0, abs=ROUND_TRIP_TOL_PX)
    assert float(cs) == pytest.approx(20.0, abs=ROUND_TRIP_TOL_PX)


def test_exterior_orientation_is_time_dependent(munich_camera):
    s0, s1 = munich_camera.position(0.0), munich_camera.position(1.0)
    assert 6.5e3 < np.linalg.norm(s1 - s0) < 8.0e3  # orbital speed [m/s]
    r0, r1 = munich_camera.rotation(0.0), munich_camera.rotation(1.0)
    assert not np.allclose(r0, r1)
    assert np.allclose(r1.T @ r1, np.eye(3), atol=1e-12)
    # rows advance along-track: the ground under row r+1 is one GSD from row r
    lon, lat = munich_camera.localize(np.array([400.0, 401.0]), np.array([600.0, 600.0]), 570.0)
    from saropt.geodesy import lonlat_to_utm

    e, n = lonlat_to_utm(lon, lat, 32632)
    assert np.hypot(np.diff(e), np.diff(n))[0] == pytest.approx(0.5, rel=1e-3)


def test_dict_round_trip(munich_camera):
    m2 = PushbroomModel.from_dict(munich_camera.to_dict())
    assert m2.project(*MUNICH) == pytest.approx(munich_camera.project(*MUNICH), abs=1e-12)


def test_rpc_fitted_to_the_pushbroom_model_within_0_01_px(munich_camera):
    from saropt.rpcfit import fit_rpc

    h_range = (MUNICH[2] - 200.0, MUNICH[2] + 1300.0)
    rpc, _ = fit_rpc(munich_camera, height_range=h_range)
    rng = np.random.default_rng(2)
    row = rng.uniform(0, 800, 2000)
    col = rng.uniform(0, 1200, 2000)
    h = rng.uniform(*h_range, 2000)
    lon, lat = munich_camera.localize(row, col, h)
    r2, c2 = rpc.project(lon, lat, h)
    assert np.max(np.hypot(r2 - row, c2 - col)) < RPC_FIT_TOL_PX


def test_berlin_view_looks_north_south_at_29_deg():
    opt = dict(OPT, off_nadir_deg=29.1, look_azimuth_deg=180.0, gsd_m=0.6)
    cam = build_pushbroom_model(13.40, 52.52, 75.0, opt, (101, 101), (50.0, 150.0))
    off, az, enu = look_angles(cam.position(0.0), 13.40, 52.52, 75.0)
    assert off == pytest.approx(29.1, abs=ANGLE_TOL_DEG)
    assert az == pytest.approx(180.0, abs=ANGLE_TOL_DEG)
    # relief displacement runs mostly along rows (the track is ~12 deg off north-south)
    r0, c0 = cam.project(13.40, 52.52, 75.0)
    r1, c1 = cam.project(13.40, 52.52, 125.0)
    assert abs(r1 - r0) > 3 * abs(c1 - c0)
