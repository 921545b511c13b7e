"""The synthetic scene by strips and blocks (issue 8) equals the whole-array path bit for bit.

- the LiDAR drawn chunk by chunk equals ``sample_lidar``'s one draw, and the chunked LAZ of
  ``generate_scene`` (:func:`saropt.scene.files.write_scene`) is the file ``write_points``
  writes for the whole cloud;
- the SAR scatterer maps, the optical reflectance map and the camera noise, formed by row
  strips, equal the former whole-grid formulas (kept below as the references) and do not
  depend on the strip height;
- ``optical_in_sar_blocks`` (truth DSM read by windows) equals ``optical_in_sar`` (whole DSM)
  for any block size, and reads windows smaller than the DSM.
"""

from __future__ import annotations

import types

import cv2
import numpy as np
import pytest
from tests.conftest import REPO_ROOT

from saropt.config import load_area
from saropt.scene import city as C

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"


@pytest.fixture(scope="module")
def tiny_area():
    return load_area(REPO_ROOT / "config" / "areas" / "tiny.yaml", SCHEMA)


@pytest.fixture(scope="module")
def tiny_scene(tiny_area):
    from saropt.scene.generate import generate_area

    return generate_area(tiny_area)


@pytest.fixture(scope="module")
def city(tiny_area):
    """A small city at the SAR's (leaf-off) date, with its clutter objects (generate_area
    drops them after rendering)."""
    from saropt.geodesy import lonlat_to_utm
    from saropt.scene import epochs as E
    from saropt.scene.city import generate_city
    from saropt.scene.geometry import GridSpec

    e, n = lonlat_to_utm(11.56, 48.14, 32632)
    grid = GridSpec(float(e) - 90.0, float(n) + 70.0, 0.5, (283, 361), 32632)
    base = generate_city(tiny_area["city"], grid, 570.0, 7)
    eps = E.epochs(tiny_area["sar"]["acquisition"], tiny_area["optical"]["acquisition"], 48.14)
    return E.city_at(base, E.plan_changes(base, eps, 7), eps["sar"], 7)[0]


# ----------------------------------------------------------------------------- references
def _old_smooth_noise(rng, shape, wavelength_px):
    rows, cols = shape
    ny = max(int(np.ceil(rows / wavelength_px)) + 1, 2)
    nx = max(int(np.ceil(cols / wavelength_px)) + 1, 2)
    coarse = rng.standard_normal((ny, nx)).astype(np.float32)
    out = cv2.resize(coarse, (int(cols), int(rows)), interpolation=cv2.INTER_CUBIC)
    out = out - out.mean()
    sd = out.std()
    return out / sd if sd > 0 else out


def _old_multiscale_noise(rng, shape, wavelengths_px, weights):
    acc = np.zeros(shape, np.float32)
    for wl, w in zip(wavelengths_px, weights):
        acc += np.float32(w) * _old_smooth_noise(rng, shape, max(float(wl), 1.5))
    sd = acc.std()
    return acc / sd if sd > 0 else acc


def _old_sar_maps(city):
    """scatterer_maps' formulas on the whole grid at once (issue 13: nothing shared)."""
    from saropt.scene import sar_scatter as S
    from saropt.scene.epochs import object_noise

    rng = np.random.default_rng([5, 21])
    p = city.grid.posting_m
    nb = len(city.buildings) + 1
    fine = _old_multiscale_noise(rng, city.dsm.shape, [w / p for w in S.TEXTURE_WAVELENGTHS_M],
                                 S.TEXTURE_WEIGHTS)
    per_building = np.exp(S.BUILDING_LOG_STD * rng.standard_normal(nb))
    per_building[0] = 1.0
    texture = np.exp(S.SAR_TEXTURE_STD[city.material] * fine).astype(np.float32)
    texture *= per_building[city.building].astype(np.float32)
    ground = city.building == 0
    cover = _old_multiscale_noise(rng, city.dsm.shape, [w / p for w in S.COVER_WAVELENGTHS_M],
                                  S.COVER_WEIGHTS)
    texture[ground] *= np.exp(S.GROUND_LOG_STD * cover[ground]).astype(np.float32)
    obj = object_noise(city.clutter.key, S.OBJECT_STREAM)
    obj_rcs = np.where(city.clutter.centre, S.OBJECT_POINT_RCS * np.exp(
        S.OBJECT_LOG_STD * obj - 0.5 * S.OBJECT_LOG_STD ** 2), 0.0).astype(np.float32)
    wall_tex = np.exp(S.FACADE_LOG_STD * rng.standard_normal(nb))
    return texture, wall_tex, obj_rcs, rng


def _old_reflectance(city):
    """reflectance_map's formulas on the whole grid at once (issue 13: nothing shared)."""
    from saropt.scene import optical_render as O
    from saropt.scene.epochs import object_noise

    rng = np.random.default_rng([5, 11])
    mat = city.material
    nb = len(city.buildings) + 1
    from scipy.special import erf

    per_building = erf(O.OWN_BUILDING_SHARE * rng.standard_normal(nb) / np.sqrt(2.0)
                       ).astype(np.float32)
    refl = np.zeros(mat.shape, np.float32)
    p = city.grid.posting_m
    table, texture = dict(O.REFLECTANCE), dict(O.TEXTURE)
    if not city.epoch.leaf_on:
        table[C.TREE], texture[C.TREE] = O.BARE_TREE_REFLECTANCE, O.BARE_TREE_TEXTURE
    fine = _old_multiscale_noise(rng, mat.shape, [w / p for w in O.OWN_FINE_WAVELENGTHS_M],
                                 O.OWN_FINE_WEIGHTS)
    for code, (mean, spread) in table.items():
        sel = mat == code
        if not sel.any():
            continue
        base = mean + spread * np.where(city.building[sel] > 0, per_building[city.building[sel]],
                                        0.0)
        refl[sel] = base * (1.0 + O.OWN_FINE_SHARE * texture[code] * fine[sel])
    ground = city.building == 0
    patches = _old_multiscale_noise(rng, mat.shape, [w / p for w in O.PATCH_WAVELENGTHS_M],
                                    O.PATCH_WEIGHTS)
    refl[ground] *= np.exp(O.GROUND_PATCH_LOG_STD * patches[ground])
    obj = city.clutter.kind > 0
    assert obj.any()
    u = 0.5 * (1.0 + object_noise(city.clutter.key[obj], O.OBJECT_STREAM) / np.sqrt(3.0))
    lo = np.array([O.OBJECT_REFLECTANCE.get(k, (0, 0))[0] for k in range(4)], np.float32)
    hi = np.array([O.OBJECT_REFLECTANCE.get(k, (0, 0))[1] for k in range(4)], np.float32)
    kind = city.clutter.kind[obj]
    refl[obj] = lo[kind] + (hi[kind] - lo[kind]) * u
    facade = rng.uniform(*O.FACADE_RANGE, nb).astype(np.float32)
    return np.clip(refl, 0.005, 0.95), facade


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


# ----------------------------------------------------------------------------- LiDAR
def test_lidar_chunks_equal_the_single_draw():
    from saropt.scene.geometry import GridSpec
    from saropt.scene.reference import (
        lidar_bounds,
        lidar_chunks,
        lidar_count,
        sample_lidar,
    )

    rng = np.random.default_rng(1)
    grid = GridSpec(1000.0, 5000.0, 0.5, (300, 400), 32632)
    city = types.SimpleNamespace(
        grid=grid, dsm=(500 + rng.standard_normal(grid.shape)).astype(np.float32))
    box = ((1010.0, 1190.0), (4870.0, 4990.0))
    whole = sample_lidar(city, box, 6.25, 0.05, 7)
    assert len(whole) == lidar_count(box, 6.25) == 135000
    for chunk in (1, 999, 50000, 10 ** 7):
        blocks = list(lidar_chunks(city, box, 6.25, 0.05, 7, chunk_points=chunk))
        assert max(len(b) for b in blocks) <= chunk
        assert _same(np.concatenate(blocks), whole), chunk
    lo, hi, n = lidar_bounds(lidar_chunks(city, box, 6.25, 0.05, 7, chunk_points=4000))
    assert n == len(whole)
    assert _same(lo, whole.min(axis=0)) and _same(hi, whole.max(axis=0))
    assert lidar_bounds([]) == (None, None, 0)


def test_scene_lidar_is_sample_lidar(tiny_scene):
    from saropt.scene.reference import sample_lidar

    sv = tiny_scene.lidar
    whole = sample_lidar(tiny_scene.city, sv.box_en, sv.density_per_m2, sv.noise_m, sv.seed)
    assert _same(tiny_scene.lidar_xyz, whole)
    assert tiny_scene.truth["lidar_points"] == len(whole) == sv.count


def test_generate_scene_laz_is_the_whole_cloud_file(tiny_scene, tiny_area, tmp_path):
    from saropt.io.las import write_points
    from saropt.scene.files import write_scene

    xyz = tiny_scene.lidar_xyz
    write_points(tmp_path / "whole.laz", xyz, epsg=tiny_scene.city.grid.epsg)
    out = {k: str(tmp_path / "scene" / v) for k, v in {
        "sar": "sar.tif", "sar_annotation": "sar.xml", "optical": "optical.tif",
        "lidar": "lidar.laz", "srtm": "srtm.tif", "tie_points": "tie_points.csv",
        "check_points": "check_points.csv", "truth_dsm": "truth_dsm.tif",
        "truth": "truth.json", "figure": "fig07.png"}.items()}
    import dataclasses

    # write_scene consumes its scene (drops the arrays it has written): give it a copy
    scene = dataclasses.replace(tiny_scene, city=dataclasses.replace(tiny_scene.city))
    write_scene(scene, out, tiny_area)
    assert scene.city.ground is None and tiny_scene.city.ground is not None
    assert (tmp_path / "scene" / "lidar.laz").read_bytes() == (tmp_path / "whole.laz").read_bytes()


# ----------------------------------------------------------------------------- renderers
def test_sar_scatterer_maps_equal_the_whole_grid_formulas(city):
    from saropt.scene.sar_scatter import scatterer_maps

    texture, wall_tex, obj_rcs, rng = _old_sar_maps(city)
    assert np.count_nonzero(obj_rcs) > 0 and np.ptp(texture) > 0
    for strip in (1, 37, 10 ** 6):
        got = scatterer_maps(city, seed=5, strip_rows=strip)
        assert _same(got.texture, texture), strip
        assert _same(got.dense_obj_rcs(city.dsm.shape), obj_rcs)
        assert _same(got.wall_tex, wall_tex)
        # the speckle that follows is drawn from the same point of the stream
        assert got.rng.bit_generator.state == rng.bit_generator.state


def test_reflectance_map_equals_the_whole_grid_formulas(city):
    from saropt.scene.optical_render import reflectance_map

    refl, facade = _old_reflectance(city)
    for strip in (1, 50, 10 ** 6):
        got, got_facade = reflectance_map(city, 5, strip_rows=strip)
        assert _same(got, refl), strip
        assert _same(got_facade, facade)


def test_camera_noise_by_strips_equals_one_draw():
    from saropt.scene.optical_render import camera_noise

    img = np.random.default_rng(3).uniform(0, 1500, (301, 257)).astype(np.float32)
    rng = np.random.default_rng([9, 12])
    noise = rng.standard_normal(img.shape).astype(np.float32)
    ref = img + noise * np.sqrt(7.0 ** 2 + np.maximum(img, 0) / 4.0)
    ref = np.clip(np.round(ref), 1, 2 ** 11 - 1).astype(np.uint16)
    for strip in (1, 64, 10 ** 6):
        assert _same(camera_noise(img, np.random.default_rng([9, 12]), read_noise_dn=7.0,
                                  strip_rows=strip), ref), strip


# ----------------------------------------------------------------------------- truth
#: the tiny area seen at Berlin's angles (paper Table 1): steeper SAR and a 29 deg optical
#: view looking south, i.e. longer occlusion marches towards both sensors
BERLIN_VIEW = {"sar": {"off_nadir_deg": 36.11, "azimuth_spacing_m": 0.6},
               "optical": {"off_nadir_deg": 29.1, "look_azimuth_deg": 180.0, "gsd_m": 0.6}}


@pytest.fixture(scope="module", params=["munich", "berlin"])
def scene_view(request, tiny_scene, tiny_area):
    if request.param == "munich":
        return tiny_scene
    import copy

    from saropt.scene.generate import generate_area
    from saropt.scene.recipe import check_area

    area = copy.deepcopy(tiny_area)
    for key, values in BERLIN_VIEW.items():
        area[key].update(values)
    check_area(area)
    return generate_area(area)


def test_optical_in_sar_by_blocks_equals_the_whole_dsm(scene_view):
    from saropt.scene.truth_reference import optical_in_sar
    from saropt.scene.truth_blocks import optical_in_sar_blocks

    sc = scene_view
    dsm = sc.city.dsm
    sar_enu = np.array(sc.truth["sar"]["to_sensor_enu"])
    opt_enu = np.array(sc.truth["optical"]["to_sensor_enu"])
    opt = sc.optical_dn.astype(np.float32)
    whole = optical_in_sar(dsm, sc.city.grid, sc.sar_model, sc.optical_rpc, opt, sar_enu, opt_enu)
    assert np.isfinite(whole[2]).mean() > 0.5 and whole[1].any() and (whole[3] > 1).any()
    windows = []

    def read(i0, i1, j0, j1):
        windows.append((i1 - i0) * (j1 - j0))
        return dsm[i0:i1, j0:j1].copy()

    for block in (53, 128, 10 ** 5):
        windows.clear()
        got = optical_in_sar_blocks(read, (dsm.min(), dsm.max()), sc.city.grid, sc.sar_model,
                                    sc.optical_rpc, opt, sar_enu, opt_enu, block_px=block)
        for a, b in zip(got, whole):
            assert _same(a, b), block
        if block == 53:
            assert len(windows) > 4 and max(windows) < dsm.size


def test_blocks_without_their_margins_differ(tiny_scene, monkeypatch):
    """Control: a block that reads only its loci (no march reach, no local-maximum margin)
    gives other pixels, so the equality above is a test of the margins."""
    from saropt.scene import truth_blocks as TB
    from saropt.scene.truth_reference import optical_in_sar

    sc = tiny_scene
    dsm = sc.city.dsm
    args = (sc.city.grid, sc.sar_model, sc.optical_rpc, sc.optical_dn.astype(np.float32),
            np.array(sc.truth["sar"]["to_sensor_enu"]), np.array(sc.truth["optical"]["to_sensor_enu"]))
    whole = optical_in_sar(dsm, *args)
    monkeypatch.setattr(TB, "march_reach_cells", lambda *a: 0.0)
    monkeypatch.setattr(TB, "ZMAX_MARGIN_CELLS", 0)
    got = TB.optical_in_sar_blocks(lambda i0, i1, j0, j1: dsm[i0:i1, j0:j1].copy(),
                                   (dsm.min(), dsm.max()), *args, block_px=53)
    assert not _same(got[2], whole[2])
