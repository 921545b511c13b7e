"""Geometric and radiometric truth of the SAR and optical renderers (issue 4).

A flat square of ground (grass) with one 30 m box building, seen by the Munich-like sensors.
"""

from __future__ import annotations

import numpy as np
import pytest

from saropt.scene import city as C
from saropt.scene.acquisition import build_pushbroom_model, build_sar_model, look_grid
from saropt.scene.geometry import GridSpec, forward_poly, inverse_poly
from saropt.scene.raycast import march_direction

#: the renderers' local polynomials vs the rigorous models [px]
POLY_TOL_PX = 0.01
#: a rendered hit point re-projected by the rigorous model vs its pixel [px]; the march
#: refines the hit to ~1e-7 of the ray, the rest is the local polynomial
HIT_TOL_PX = 0.02
#: centroid of a rendered point target vs its rigorous projection [px] (PSF, sampling)
TARGET_TOL_PX = 0.3
#: single-look amplitude CV: sqrt(4/pi - 1) = 0.5227, +- estimation noise of ~1e5 samples
CV_RAYLEIGH = np.sqrt(4 / np.pi - 1)
CV_TOL = 0.01

LON, LAT, H0 = 11.56, 48.14, 570.0
BOX_HALF_M, BOX_HEIGHT_M = 10.0, 30.0
SAR = {"off_nadir_deg": 22.99, "pass": "descending", "altitude_m": 514e3, "frequency_hz": 9.65e9,
       "range_spacing_m": 0.45, "azimuth_spacing_m": 0.85, "acquisition": "2015-03-22T05:25:00Z",
       "aim_offset_m": [0.0, 0.0]}
OPT = {"off_nadir_deg": 5.2, "look_azimuth_deg": 100.0, "pass": "descending", "altitude_m": 770e3,
       "gsd_m": 0.5, "aim_offset_m": [0.0, 0.0], "attitude_drift_urad_s": [3.0, -2.0, 1.0]}


def _flat_city(with_box=True, target=None):
    from saropt.geodesy import lonlat_to_utm

    e, n = lonlat_to_utm(LON, LAT, 32632)
    rows = cols = 400  # 200 m at 0.5 m
    grid = GridSpec(float(e) - 100.0, float(n) + 100.0, 0.5, (rows, cols), 32632)
    ground = np.full((rows, cols), H0, np.float32)
    dsm = ground.copy()
    material = np.full((rows, cols), C.GRASS, np.uint8)
    building = np.zeros((rows, cols), np.int32)
    buildings = []
    if with_box:
        k = int(BOX_HALF_M / 0.5)
        sl = (slice(200 - k, 200 + k), slice(200 - k, 200 + k))
        dsm[sl] = H0 + BOX_HEIGHT_M
        material[sl] = C.ROOF_FLAT
        building[sl] = 1
        buildings = [{"id": 1, "kind": "tower", "footprint_en": [], "base_m": H0,
                      "height_m": BOX_HEIGHT_M, "roof": "flat"}]
    if target is not None:
        material[target] = C.ROOF_TILE
    return C.City(grid, dsm, ground, material, building, buildings, np.zeros((0, 4)))


@pytest.fixture(scope="module")
def sensors():
    sar = build_sar_model(LON, LAT, H0, SAR, (301, 251), (H0 - 5, H0 + 40))
    opt = build_pushbroom_model(LON, LAT, H0, OPT, (341, 341), (H0 - 5, H0 + 40))
    return sar, opt


def test_local_polynomials_match_the_rigorous_models(sensors):
    sar, opt = sensors
    city = _flat_city()
    g = city.grid
    fwd = forward_poly(sar, g, (H0 - 5, H0 + 40))
    rng = np.random.default_rng(0)
    i, j, h = rng.uniform(0, 399, 300), rng.uniform(0, 399, 300), rng.uniform(H0 - 5, H0 + 40, 300)
    lon, lat = g.ij_to_lonlat(i, j)
    r, c = sar.project(lon, lat, h)
    rp, cp = fwd(i, j, h)
    assert np.max(np.hypot(rp - r, cp - c)) < POLY_TOL_PX
    inv = inverse_poly(opt, g, ((0, 340), (0, 340)), (H0 - 5, H0 + 40))
    assert inv.max_error < POLY_TOL_PX


def test_optical_pixels_see_what_the_pushbroom_model_projects_there(sensors):
    from saropt.scene.optical_render import reflectance_map, render_optical

    _, opt = sensors
    city = _flat_city()
    inv = inverse_poly(opt, city.grid, ((0, 340), (0, 340)), (H0 - 1, H0 + BOX_HEIGHT_M + 1))
    sun = np.array([0.3, -0.5, 0.81])
    sun /= np.linalg.norm(sun)
    refl, fac = reflectance_map(city, 1)
    dn, hit = render_optical(city, refl, fac, inv, opt.shape, sun,
                             march_direction(sun, 0.5), blur_sigma_px=0.6, gain_dn=2500.0,
                             read_noise_dn=3.0, seed=1)
    assert dn.dtype == np.uint16 and dn.max() < 2048
    rr, cc = np.mgrid[0:341:17, 0:341:17]
    i, j, z = hit[rr, cc, 0], hit[rr, cc, 1], hit[rr, cc, 2]
    lon, lat = city.grid.ij_to_lonlat(i, j)
    r, c = opt.project(lon, lat, z)
    assert np.max(np.hypot(r - rr, c - cc)) < HIT_TOL_PX


def test_optical_point_target_lands_where_the_model_projects_it(sensors):
    from saropt.scene.optical_render import render_optical

    _, opt = sensors
    t = (slice(149, 152), slice(249, 252))  # 1.5 m bright square centred on cell (150, 250)
    city = _flat_city(with_box=False, target=t)
    refl = np.full(city.dsm.shape, 0.02, np.float32)
    refl[t] = 0.9
    inv = inverse_poly(opt, city.grid, ((0, 340), (0, 340)), (H0 - 1, H0 + 1))
    sun = np.array([0.0, 0.0, 1.0])
    dn, _ = render_optical(city, refl, np.zeros(2, np.float32), inv, opt.shape, sun,
                           march_direction(sun, 0.5), blur_sigma_px=0.6, gain_dn=2000.0,
                           read_noise_dn=0.0, seed=1)
    lon, lat = city.grid.ij_to_lonlat(150.0, 250.0)
    r0, c0 = opt.project(lon, lat, H0)
    w = dn.astype(float) - np.median(dn)
    win = w[int(r0) - 6:int(r0) + 7, int(c0) - 6:int(c0) + 7].clip(0)
    rr, cc = np.mgrid[int(r0) - 6:int(r0) + 7, int(c0) - 6:int(c0) + 7]
    assert (win * rr).sum() / win.sum() == pytest.approx(r0, abs=TARGET_TOL_PX)
    assert (win * cc).sum() / win.sum() == pytest.approx(c0, abs=TARGET_TOL_PX)


def test_sar_point_target_lands_where_the_range_doppler_model_projects_it(sensors):
    from saropt.scene.sar_render import render_sar

    sar, _ = sensors
    t = (slice(120, 121), slice(280, 281))
    city = _flat_city(with_box=False, target=t)
    city.material[:] = C.WATER
    city.material[t] = C.ROOF_TILE
    fwd = forward_poly(sar, city.grid, (H0 - 1, H0 + 1))
    lon, lat = city.grid.ij_to_lonlat(120.0, 280.0)
    r0, c0 = sar.project(lon, lat, H0)
    empty = _flat_city(with_box=False)
    empty.material[:] = C.WATER
    lg = look_grid(sar, city.grid, H0)
    rr, cc = np.mgrid[int(r0) - 4:int(r0) + 5, int(c0) - 4:int(c0) + 5]
    acc = np.zeros(2)
    wsum = 0.0
    for seed in range(8):
        # same seed: same speckle and clutter points; the difference is the target's power
        amp, _, _ = render_sar(city, fwd, lg, sar.shape, seed=seed)
        ref, _, _ = render_sar(empty, fwd, lg, sar.shape, seed=seed)
        w = amp[rr, cc].astype(float) ** 2 - ref[rr, cc].astype(float) ** 2
        acc += [(w * rr).sum(), (w * cc).sum()]
        wsum += w.sum()
    assert acc[0] / wsum == pytest.approx(r0, abs=TARGET_TOL_PX)
    assert acc[1] / wsum == pytest.approx(c0, abs=TARGET_TOL_PX)


def test_sar_layover_towards_and_shadow_away_from_the_sensor(sensors):
    from saropt.scene.sar_render import render_sar

    sar, _ = sensors
    city = _flat_city()
    g = city.grid
    fwd = forward_poly(sar, g, (H0 - 1, H0 + BOX_HEIGHT_M + 1))
    lg = look_grid(sar, g, H0)
    amp, visible, _ = render_sar(city, fwd, lg, sar.shape, seed=3)
    # layover: the roof centre images at nearer range than its foot
    lon, lat = g.ij_to_lonlat(200.0, 200.0)
    _, c_roof = sar.project(lon, lat, H0 + BOX_HEIGHT_M)
    _, c_foot = sar.project(lon, lat, H0)
    assert c_roof < c_foot - 20  # 30 m / tan(25 deg) ground = 28 m slant... in pixels
    # radar shadow: on the far side of the box (away from the sensor) the ground is hidden
    away = -lg[2, 2, :2] / np.linalg.norm(lg[2, 2, :2])  # (east, north) away from the sensor
    shadow_len = BOX_HEIGHT_M * np.tan(np.arccos(lg[2, 2, 2]))
    k = int(BOX_HALF_M / 0.5)
    d = (BOX_HALF_M + 0.5 * shadow_len) / 0.5  # halfway along the shadow [cells]
    si, sj = int(200 - away[1] * d), int(200 + away[0] * d)
    oi, oj = int(200 + away[1] * 3 * k), int(200 - away[0] * 3 * k)  # open ground, sensor side
    assert not visible[si, sj] and visible[oi, oj]
    lon_s, lat_s = g.ij_to_lonlat(float(si), float(sj))
    lon_o, lat_o = g.ij_to_lonlat(float(oi), float(oj))
    rs, cs = sar.project(lon_s, lat_s, H0)
    ro, co = sar.project(lon_o, lat_o, H0)

    def mean_amp(r, c):
        return float(np.mean(amp[int(r) - 3:int(r) + 4, int(c) - 2:int(c) + 3]))

    # shadow is at the noise floor (-19 dB), open grass about -11 dB
    assert mean_amp(rs, cs) < 0.5 * mean_amp(ro, co)
    assert cs > c_foot  # the shadow lies at far range


def test_sun_shadow_on_the_anti_sun_side(sensors):
    from saropt.scene.optical_render import reflectance_map, render_optical

    _, opt = sensors
    city = _flat_city()
    g = city.grid
    inv = inverse_poly(opt, g, ((0, 340), (0, 340)), (H0 - 1, H0 + BOX_HEIGHT_M + 1))
    az, el = np.radians(135.0), np.radians(45.0)
    sun = np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)])
    refl, fac = reflectance_map(city, 1)
    dn, _ = render_optical(city, refl, fac, inv, opt.shape, sun, march_direction(sun, 0.5),
                           blur_sigma_px=0.6, gain_dn=2500.0, read_noise_dn=3.0, seed=1)
    # 10 m beyond the box on the anti-sun side (north-west) vs 10 m beyond on the sun side
    off = (BOX_HALF_M + 10.0) / 0.5 / np.sqrt(2)
    pts = {"shadow": (200 - off, 200 - off), "sunlit": (200 + off, 200 + off)}
    mean = {}
    for name, (i, j) in pts.items():
        lon, lat = g.ij_to_lonlat(i, j)
        r, c = opt.project(lon, lat, H0)
        mean[name] = float(np.mean(dn[int(r) - 3:int(r) + 4, int(c) - 3:int(c) + 4]))
    assert mean["shadow"] < 0.5 * mean["sunlit"]


def test_single_look_speckle_coefficient_of_variation():
    from saropt.scene.sar_render import form_image

    rng = np.random.default_rng(5)
    intensity = np.full((400, 400), 2.0, np.float32)
    amp = form_image(intensity, np.zeros((400, 400), np.complex64), rng)
    a = amp[20:-20, 20:-20].astype(float)
    assert a.std() / a.mean() == pytest.approx(CV_RAYLEIGH, abs=CV_TOL)


def test_rendered_lawn_has_single_look_speckle_statistics(sensors):
    from saropt.scene.sar_render import render_sar

    sar, _ = sensors
    city = _flat_city(with_box=False)
    fwd = forward_poly(sar, city.grid, (H0 - 1, H0 + 1))
    _, _, stats = render_sar(city, fwd, look_grid(sar, city.grid, H0), sar.shape, seed=9)
    assert stats["homogeneous_windows"] > 30
    # median CV of 9 x 9 windows: Rayleigh 0.523, slightly low for a small correlated sample
    assert stats["homogeneous_cv"] == pytest.approx(CV_RAYLEIGH, abs=0.05)


def test_sar_image_is_the_same_for_any_thread_count(sensors):
    """The renderer sums fixed row chunks (sizes.SAR_RENDER_CHUNKS) in order, so a rule run
    with --cores 1 renders the bits a 2- or 4-thread run does (it used to split by threads)."""
    import numba

    from saropt.scene.sar_render import render_sar

    sar, _ = sensors
    city = _flat_city()
    fwd = forward_poly(sar, city.grid, (H0 - 1, H0 + BOX_HEIGHT_M + 1))
    lg = look_grid(sar, city.grid, H0)
    before = numba.get_num_threads()
    images = []
    try:
        for threads in (1, 2, min(4, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            images.append(render_sar(city, fwd, lg, sar.shape, seed=3))
    finally:
        numba.set_num_threads(before)
    for amp, visible, stats in images[1:]:
        assert np.array_equal(amp, images[0][0]) and np.array_equal(visible, images[0][1])
        assert stats == images[0][2]
