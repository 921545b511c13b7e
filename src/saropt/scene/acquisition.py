"""The two sensors of a synthetic study area, built from its recipe (paper Table 1).

SAR: TerraSAR-X-like, zero-Doppler, right-looking, circular orbit at ``altitude_m`` with the
real 97.44 deg inclination, so an ascending pass heads about -12 deg (NNW) and looks east,
a descending pass heads about 192 deg and looks west. The image grid (line interval from the
azimuth pixel spacing on the ground, slant-range spacing) is sized to cover the whole DSM.

Optical: WorldView-2-like pushbroom, descending 97.2 deg orbit at ``altitude_m``; the
satellite is placed (right ascension of the node and argument of latitude solved by Newton)
so that the scene centre is seen at ``off_nadir_deg`` with the requested look azimuth, the
camera is fixed in the orbital frame (attitude rotating at the orbital rate) plus a small
linear and quadratic attitude drift, and the pixel pitch / line interval give the requested
ground sample distance at the scene centre.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.optimize import fsolve

from saropt.errors import ConfigError
from saropt.geodesy import WGS84_A, geodetic_to_ecef, lonlat_to_utm, utm_epsg
from saropt.scene.geometry import (
    TSX_INCLINATION_DEG,
    WV2_INCLINATION_DEG,
    incidence_from_off_nadir,
    look_angles,
    offset_lonlat,
)
from saropt.sensors.pushbroom import PushbroomModel

log = logging.getLogger(__name__)

#: speed of light [m/s]
SPEED_OF_LIGHT = 299792458.0
#: time span of the pushbroom position polynomial fit, either side of t = 0 [s]
POSITION_FIT_HALF_SPAN_S = 4.0
#: wanted accuracy of the off-nadir / azimuth placement of the optical satellite [deg]
PLACEMENT_TOL_DEG = 1e-9


def _ground_spacing(model, r0, c0, dr, dc, h) -> float:
    lon, lat = model.localize(np.array([r0 - dr, r0 + dr]), np.array([c0 - dc, c0 + dc]), h)
    epsg = utm_epsg(float(lon[0]), float(lat[0]))
    e, n = lonlat_to_utm(lon, lat, epsg)
    return float(np.hypot(e[1] - e[0], n[1] - n[0]) / (2 * max(dr, dc)))


def build_sar_model(lon: float, lat: float, h: float, sar: dict, shape, h_range):
    """Range-Doppler model of the synthetic SAR image.

    Parameters
    ----------
    lon, lat, h : scene centre [deg, deg, m ellipsoidal].
    sar : the area's ``sar`` recipe (off_nadir_deg, pass, altitude_m, frequency_hz,
        range_spacing_m, azimuth_spacing_m, acquisition, aim_offset_m).
    shape : (rows, cols) of the image; its centre pixel sees the aim point.
    h_range : (h_min, h_max) [m] of the scene.
    """
    from saropt.sensors.sar_synthetic import synthetic_model

    alon, alat = offset_lonlat(lon, lat, *sar["aim_offset_m"])
    kw = dict(off_nadir_deg=float(sar["off_nadir_deg"]),
              wavelength_m=SPEED_OF_LIGHT / float(sar["frequency_hz"]),
              range_pixel_spacing_m=float(sar["range_spacing_m"]), look_side="right",
              ascending=sar["pass"] == "ascending", altitude_m=float(sar["altitude_m"]),
              inclination_deg=TSX_INCLINATION_DEG, epoch=str(sar["acquisition"]).rstrip("Z"))
    li0 = 1e-4
    m0 = synthetic_model(alon, alat, h, rows=1001, cols=1001, line_interval=li0, **kw)
    spacing = _ground_spacing(m0, 500.0, 500.0, 50.0, 0.0, h)
    line_interval = li0 * float(sar["azimuth_spacing_m"]) / spacing
    model = synthetic_model(alon, alat, h, rows=int(shape[0]), cols=int(shape[1]),
                            line_interval=line_interval, height_range=tuple(h_range), **kw)
    log.info("SAR model %s", model)
    return model


def _destination(lon, lat, azimuth_deg, dist_m, radius_m=WGS84_A):
    """Point at great-circle distance dist_m in direction azimuth_deg (sphere)."""
    la, lo, az = np.radians(lat), np.radians(lon), np.radians(azimuth_deg)
    d = dist_m / radius_m
    la2 = np.arcsin(np.sin(la) * np.cos(d) + np.cos(la) * np.sin(d) * np.cos(az))
    lo2 = lo + np.arctan2(np.sin(az) * np.sin(d) * np.cos(la), np.cos(d) - np.sin(la) * np.sin(la2))
    return float(np.degrees(lo2)), float(np.degrees(la2))


def _place_satellite(lon, lat, h, off_nadir, look_az, altitude, inclination, descending):
    """(raan, u0) of a circular orbit whose t = 0 position sees (lon, lat, h) as asked."""
    from saropt.sensors.orbit import circular_orbit_states

    inc = incidence_from_off_nadir(off_nadir, altitude, WGS84_A)
    nlon, nlat = _destination(lon, lat, look_az + 180.0, WGS84_A * np.radians(inc - off_nadir))
    i = np.radians(inclination)
    su = np.sin(np.radians(nlat)) / np.sin(i)
    if abs(su) > 1:
        raise ConfigError(f"latitude {lat} never overflown at inclination {inclination}",
                          field="optical.off_nadir_deg")
    u0 = np.arcsin(su)
    if descending:
        u0 = np.pi - u0
    raan = np.radians(nlon) - np.arctan2(np.cos(i) * np.sin(u0), np.cos(u0))

    def state(x):
        p, v = circular_orbit_states(np.zeros(1), altitude_m=altitude, inclination_deg=inclination,
                                     raan_deg=np.degrees(x[0]), arg_latitude0_deg=np.degrees(x[1]))
        return p[0], v[0]

    def resid(x):
        off, az, _ = look_angles(state(x)[0], lon, lat, h)
        return [off - off_nadir, ((az - look_az + 180.0) % 360.0) - 180.0]

    x, info, ok, msg = fsolve(resid, [raan, u0], full_output=True, xtol=1e-13)
    if ok != 1 or np.max(np.abs(resid(x))) > 1e-6:
        raise ConfigError(f"cannot place the optical satellite: {msg}", field="optical")
    p, v = state(x)
    return p, v, float(np.degrees(x[0])), float(np.degrees(x[1]))


def build_pushbroom_model(lon: float, lat: float, h: float, opt: dict, shape, h_range):
    """Pushbroom model of the synthetic optical image (see the module docstring); its
    centre pixel sees the aim point; ``shape`` (rows, cols)."""
    from saropt.sensors.orbit import circular_orbit_states

    alon, alat = offset_lonlat(lon, lat, *opt["aim_offset_m"])
    alt = float(opt["altitude_m"])
    s0, v0, raan, u0 = _place_satellite(alon, alat, h, float(opt["off_nadir_deg"]),
                                        float(opt["look_azimuth_deg"]), alt,
                                        WV2_INCLINATION_DEG, opt["pass"] == "descending")
    t = np.linspace(-POSITION_FIT_HALF_SPAN_S, POSITION_FIT_HALF_SPAN_S, 33)
    pos, _ = circular_orbit_states(t, altitude_m=alt, inclination_deg=WV2_INCLINATION_DEG,
                                   raan_deg=raan, arg_latitude0_deg=u0)
    vander = np.vander(t, 5, increasing=True)
    pcoef = np.linalg.lstsq(vander, pos, rcond=None)[0]
    tgt = np.array(geodetic_to_ecef(alon, alat, h))
    z = (tgt - s0) / np.linalg.norm(tgt - s0)
    x = v0 - (v0 @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r0 = np.column_stack([x, y, z])
    omega = np.cross(s0, v0) / (s0 @ s0)
    drift = np.asarray(opt["attitude_drift_urad_s"], float) * 1e-6
    acoef = np.stack([np.zeros(3), r0.T @ omega + drift, 0.25 * drift])
    gsd = float(opt["gsd_m"])
    rng = float(np.linalg.norm(tgt - s0))
    ifov, dt = gsd / rng, gsd / 7000.0

    def make(row0=0.0, col0=0.0, shape=(3, 3)):
        return PushbroomModel(position_coeffs=pcoef, attitude_coeffs=acoef, r0=r0,
                              line_interval_s=dt, row0=row0, col0=col0, ifov_rad=ifov,
                              shape=shape, height_range=tuple(h_range))

    for _ in range(3):
        m = make()
        dt *= gsd / _ground_spacing(m, 0.0, 0.0, 20.0, 0.0, h)
        ifov *= gsd / _ground_spacing(m, 0.0, 0.0, 0.0, 20.0, h)
    rows, cols = int(shape[0]), int(shape[1])
    row0, col0 = (rows - 1) / 2, (cols - 1) / 2
    model = make(row0, col0, shape)
    off, az, _ = look_angles(s0, alon, alat, h)
    log.info("optical model %s: off-nadir %.3f deg, look azimuth %.2f deg", model, off, az)
    return model


def sensor_position(model, lon, lat, h) -> np.ndarray:
    """ECEF position [m] of the sensor when it images ground points (range-Doppler,
    pushbroom, or any model with ``position(t)`` / ``sensor_state(row)``), shape (..., 3)."""
    row, _ = model.project(lon, lat, h)
    if hasattr(model, "sensor_state"):
        return model.sensor_state(row)[0]
    return model.position(model.time_of_row(row))


def look_grid(model, grid, h: float, n: int = 5) -> np.ndarray:
    """(n, n, 3) unit ENU vectors ground -> sensor on an n x n grid spanning the DSM."""
    from saropt.geodesy import enu_basis

    rows, cols = grid.shape
    ii, jj = np.meshgrid(np.linspace(0, rows - 1, n), np.linspace(0, cols - 1, n), indexing="ij")
    lon, lat = grid.ij_to_lonlat(ii, jj)
    s = sensor_position(model, lon, lat, np.full(lon.shape, h))
    p = np.stack(geodetic_to_ecef(lon, lat, np.full(lon.shape, h)), -1)
    d = (s - p) / np.linalg.norm(s - p, axis=-1, keepdims=True)
    out = np.empty(d.shape)
    for a in range(n):
        for b in range(n):
            out[a, b] = enu_basis(float(lon[a, b]), float(lat[a, b])) @ d[a, b]
    return out
