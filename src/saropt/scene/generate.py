"""Generate one synthetic study area in memory: city, both images, reference data, truth.

:func:`generate_area` takes a validated area dictionary (``kind: synthetic``, see
``workflow/schemas/area.schema.yaml``) and returns a :class:`Scene`; the workflow script
``generate_scene.py`` writes it. Order: the sensors first (Table 1 geometry, image sizes
from the study sub-scene plus a margin), the DSM grid as the bounding box of both images'
ground footprints over the scene's height range plus the city margin (for layover,
radar shadow and sun shadows cast from outside), the city, the renderers, the optical
vendor RPC (fitted to the pushbroom model, then biased), LiDAR, SRTM, points.

Bias convention (``truth["optical_rpc_bias_px"]``): the image-space shift, in pixels of the
*preprocessed* optical image (``pixel_spacing_m``), that must be *added* to the delivered
RPC's projection to obtain the true image position (the n0 / m0 of the block adjustment,
paper Table 3): ``row_true = row_rpc + bias.row``. In the raw image the shift is
bias * pixel_spacing_m / gsd_m, folded into LINE_OFF / SAMP_OFF (``LINE_OFF -= ...``).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from saropt.streaming import sizes
from saropt.errors import ConfigError
from saropt.geodesy import lonlat_to_utm, utm_epsg
from saropt.scene.acquisition import build_pushbroom_model, build_sar_model, look_grid
from saropt.scene.city import City, generate_city
from saropt.scene.geometry import (
    GridSpec,
    forward_poly,
    incidence_from_off_nadir,
    inverse_poly,
    look_angles,
    sun_position,
)
from saropt.scene.raycast import local_max_map, march_direction
from saropt.streaming.windows import strips

if TYPE_CHECKING:
    from affine import Affine

    from saropt.io.points import PointTable
    from saropt.sensors.range_doppler import RangeDopplerModel

log = logging.getLogger(__name__)

#: extra height above the tallest building and below the terrain in the nominal range [m]
HEIGHT_PAD_M = 25.0
#: tie / check points lie within this share of the sub-scene's half-size from its centre
POINT_CROP_SHARE = 0.45


@dataclass(frozen=True)
class LidarSurvey:
    """The LiDAR of an area, drawn on demand (:func:`saropt.scene.reference.lidar_chunks`):
    box ((e0, e1), (n0, n1)) [m], density [1/m^2], noise std [m], seed."""

    box_en: tuple
    density_per_m2: float
    noise_m: float
    seed: int

    @property
    def count(self) -> int:
        from saropt.scene.reference import lidar_count

        return lidar_count(self.box_en, self.density_per_m2)


@dataclass
class Scene:
    """Everything generate_scene writes (arrays in memory, the LiDAR drawn on demand).

    ``city`` is the city at the SAR's date (:data:`saropt.scene.epochs.REFERENCE_EPOCH`):
    the LiDAR, the truth DSM, SRTM and the points are of it; ``truth["change"]`` says what
    differs at the optical's date.
    """

    city: City
    sar_model: RangeDopplerModel
    sar_amplitude: np.ndarray
    optical_model: object
    optical_dn: np.ndarray
    optical_rpc: object
    lidar: LidarSurvey
    srtm_geoid: np.ndarray
    srtm_transform: Affine
    tie: PointTable
    check: PointTable
    truth: dict = field(default_factory=dict)

    def lidar_chunks(self, chunk_points: int | None = None):
        """The LiDAR points as (k, 3) blocks [m] (easting, northing, ellipsoidal height)."""
        from saropt.scene.reference import LIDAR_CHUNK_POINTS, lidar_chunks

        sv = self.lidar
        return lidar_chunks(self.city, sv.box_en, sv.density_per_m2, sv.noise_m, sv.seed,
                            chunk_points=chunk_points or LIDAR_CHUNK_POINTS)

    @property
    def lidar_xyz(self) -> np.ndarray:
        """All LiDAR points, (N, 3) [m] (a copy made on each call)."""
        blocks = list(self.lidar_chunks())
        return np.concatenate(blocks) if blocks else np.zeros((0, 3))


#: a DSM cell whose height differs by more than this between the two dates has changed [m]
CHANGE_THRESHOLD_M = 0.5
CHANGE_STRIP_ROWS = sizes.CHANGE_STRIP_ROWS  # saropt.streaming.sizes


def _changed_share(dsm_a, dsm_b) -> dict:
    """Share of DSM cells whose height differs by more than CHANGE_THRESHOLD_M."""
    n = 0
    for a, b in strips(dsm_a.shape[0], CHANGE_STRIP_ROWS):
        sl = slice(a, b)
        n += int(np.count_nonzero(np.abs(dsm_a[sl] - dsm_b[sl]) > CHANGE_THRESHOLD_M))
    return {"cells": n, "fraction": n / float(dsm_a.size)}


def _absent_sites(city, plan) -> list:
    """Where the buildings absent at one date stand at the other: [{"epoch_absent", "id",
    "lon", "lat", "h"}] (footprint centre, mid height) for figures and checks."""
    from saropt.geodesy import utm_to_lonlat

    by_id = {b["id"]: b for b in city.buildings}
    out = []
    for epoch, ids in sorted(plan.absent.items()):
        for bid in sorted(ids):
            b = by_id[bid]
            e, n = np.asarray(b["footprint_en"]).mean(0)
            lon, lat = utm_to_lonlat(np.array([e]), np.array([n]), city.grid.epsg)
            out.append({"epoch_absent": epoch, "id": int(bid), "lon": float(lon[0]),
                        "lat": float(lat[0]), "h": float(b["base_m"] + 0.5 * b["height_m"])})
    return out


def image_shapes(area: dict, pixel_spacing_m: float):
    """Raw SAR and optical image sizes: the study sub-scene plus image_margin_m each side."""
    st, sar, opt = area["study"], area["sar"], area["optical"]
    span_r = st["rows"] * pixel_spacing_m + 2 * st["image_margin_m"]
    span_c = st["cols"] * pixel_spacing_m + 2 * st["image_margin_m"]
    from saropt.geodesy import WGS84_A

    inc = np.radians(incidence_from_off_nadir(sar["off_nadir_deg"], sar["altitude_m"], WGS84_A))
    sar_shape = (int(np.ceil(span_r / sar["azimuth_spacing_m"])) | 1,
                 int(np.ceil(span_c * np.sin(inc) / sar["range_spacing_m"])) | 1)
    gsd = opt["gsd_m"]
    opt_shape = (int(np.ceil(span_r / gsd)) | 1, int(np.ceil(span_c / gsd)) | 1)
    return sar_shape, opt_shape


def nominal_height_range(area: dict) -> tuple[float, float]:
    c = area["city"]
    h0 = float(area["mean_height_m"])
    return (h0 - 4 * c["terrain_std_m"] - HEIGHT_PAD_M,
            h0 + 4 * c["terrain_std_m"] + c["building_height_m"][1] + HEIGHT_PAD_M)


def footprint_grid(models, shapes, h_range, epsg: int, margin_m: float, posting_m: float):
    """DSM grid: bounding box of the images' footprints at both heights, plus a margin."""
    es, ns = [], []
    for model, (rows, cols) in zip(models, shapes):
        t = np.linspace(0, 1, 9)
        rr = np.concatenate([t * (rows - 1), np.full(9, rows - 1.0), (1 - t) * (rows - 1), np.zeros(9)])
        cc = np.concatenate([np.zeros(9), t * (cols - 1), np.full(9, cols - 1.0), (1 - t) * (cols - 1)])
        for h in h_range:
            lon, lat = model.localize(rr, cc, np.full(rr.shape, h))
            e, n = lonlat_to_utm(lon, lat, epsg)
            es.append(e)
            ns.append(n)
    es, ns = np.concatenate(es), np.concatenate(ns)
    e0 = np.floor((es.min() - margin_m) / posting_m) * posting_m
    e1 = np.ceil((es.max() + margin_m) / posting_m) * posting_m
    n0 = np.floor((ns.min() - margin_m) / posting_m) * posting_m
    n1 = np.ceil((ns.max() + margin_m) / posting_m) * posting_m
    shape = (int(round((n1 - n0) / posting_m)), int(round((e1 - e0) / posting_m)))
    return GridSpec(float(e0), float(n1), float(posting_m), shape, int(epsg))


def generate_area(area: dict, *, pixel_spacing_m: float = 1.0) -> Scene:
    """Generate the synthetic study area described by ``area`` (see the module docstring)."""
    from saropt.rpcfit import fit_rpc
    from saropt.scene import epochs as E
    from saropt.scene import optical_render, reference, sar_render

    if area.get("kind") != "synthetic":
        raise ConfigError(f"area kind {area.get('kind')!r}: only synthetic areas are generated",
                          field="kind")
    timings = {}
    t0 = time.perf_counter()
    seed = int(area["seed"])
    lon, lat = float(area["centre"]["lon"]), float(area["centre"]["lat"])
    h0 = float(area["mean_height_m"])
    epsg = int(area.get("utm_epsg") or utm_epsg(lon, lat))
    sar_cfg, opt_cfg, city_cfg, ref = area["sar"], area["optical"], area["city"], area["reference"]
    sar_shape, opt_shape = image_shapes(area, pixel_spacing_m)
    h_nom = nominal_height_range(area)
    sar = build_sar_model(lon, lat, h0, sar_cfg, sar_shape, h_nom)
    pb = build_pushbroom_model(lon, lat, h0, opt_cfg, opt_shape, h_nom)
    grid = footprint_grid((sar, pb), (sar_shape, opt_shape), h_nom, epsg, city_cfg["margin_m"],
                          city_cfg["posting_m"])
    timings["sensors_s"] = time.perf_counter() - t0
    t = time.perf_counter()
    city = generate_city(city_cfg, grid, h0, seed)
    timings["city_s"] = time.perf_counter() - t
    # the clutter objects come later, at each date: room for the tallest on the tallest roof
    h_range = (float(city.dsm.min()) - 1.0,
               float(city.dsm.max()) + 1.0 + E.ROOF_OBJECT_HEIGHT_M[1])
    log.info("DSM grid %s (%.1f Mcells), heights %.1f .. %.1f m", grid.shape,
             grid.shape[0] * grid.shape[1] / 1e6, *h_range)

    # the optical's date first, on a copy of the base city; then the base city becomes the
    # SAR's date in place (the reference date: LiDAR, truth DSM, points), so two cities at most
    t = time.perf_counter()
    eps = E.epochs(sar_cfg["acquisition"], opt_cfg["acquisition"], lat)
    plan = E.plan_changes(city, eps, seed)
    opt_city, opt_stats = E.city_at(city, plan, eps["optical"], seed, copy=True)
    refl, facade = optical_render.reflectance_map(opt_city, seed)
    timings["optical_city_s"] = time.perf_counter() - t

    t = time.perf_counter()
    inv = inverse_poly(pb, grid, ((-0.5, opt_shape[0] - 0.5), (-0.5, opt_shape[1] - 0.5)),
                       h_range, "optical (row, col, h) -> (i, j)")
    opt_look = look_grid(pb, grid, h0, n=2)[0, 0]
    sun_az, sun_el = sun_position(lon, lat, opt_cfg["acquisition"])
    if sun_el <= 5.0:
        raise ConfigError(f"sun elevation {sun_el:.1f} deg at {opt_cfg['acquisition']}: the "
                          "optical image would be dark", field="optical.acquisition")
    a, e = np.radians(sun_az), np.radians(sun_el)
    sun = np.array([np.sin(a) * np.cos(e), np.cos(a) * np.cos(e), np.sin(e)])
    dn, _ = optical_render.render_optical(
        opt_city, refl, facade, inv, opt_shape, sun, march_direction(sun, grid.posting_m),
        blur_sigma_px=opt_cfg["blur_sigma_px"], gain_dn=opt_cfg["gain_dn"],
        read_noise_dn=opt_cfg["read_noise_dn"], seed=seed, hit_map=False)
    del refl
    opt_dsm = opt_city.dsm
    del opt_city
    timings["optical_render_s"] = time.perf_counter() - t
    log.info("optical rendered (%.1f s)", timings["optical_render_s"])

    t = time.perf_counter()
    city, sar_stats = E.city_at(city, plan, eps["sar"], seed, copy=False)
    changed = _changed_share(city.dsm, opt_dsm)
    del opt_dsm
    scatterers = sar_render.scatterer_maps(city, seed=seed)
    zmax = local_max_map(city.dsm)
    fwd = forward_poly(sar, grid, h_range, "SAR (i, j, h) -> (row, col)")
    sar_look = look_grid(sar, grid, h0)
    amp, _, speckle = sar_render.render_sar(city, fwd, sar_look, sar_shape, seed=seed,
                                            calibration=sar_cfg["calibration"],
                                            scatterers=scatterers, zmax_map=zmax)
    del scatterers
    city.clutter = None
    timings["sar_render_s"] = time.perf_counter() - t
    log.info("SAR rendered (%.1f s)", timings["sar_render_s"])

    t = time.perf_counter()
    rpc_range = (h0 + opt_cfg["rpc_height_min_m"], h0 + opt_cfg["rpc_height_max_m"])
    rpc_true, report = fit_rpc(pb, height_range=rpc_range)
    bias = opt_cfg["rpc_bias_px"]
    f_row = pixel_spacing_m / opt_cfg["gsd_m"]
    f_col = pixel_spacing_m / opt_cfg["gsd_m"]
    rpc = rpc_true.copy(LINE_OFF=rpc_true.line_off - bias["row"] * f_row,
                        SAMP_OFF=rpc_true.samp_off - bias["col"] * f_col)
    timings["rpc_fit_s"] = time.perf_counter() - t

    t = time.perf_counter()
    e_c, n_c = lonlat_to_utm(lon, lat, epsg)
    half_e = 0.5 * area["study"]["cols"] * pixel_spacing_m + ref["lidar_margin_m"]
    half_n = 0.5 * area["study"]["rows"] * pixel_spacing_m + ref["lidar_margin_m"]
    box = ((float(e_c) - half_e, float(e_c) + half_e), (float(n_c) - half_n, float(n_c) + half_n))
    lidar = LidarSurvey(box, float(ref["lidar_density_per_m2"]), float(ref["lidar_noise_m"]), seed)
    srtm, srtm_tr = reference.make_srtm(city, bias_m=ref["srtm_bias_m"], noise_m=ref["srtm_noise_m"],
                                        seed=seed)
    inner = ((float(e_c) - 0.8 * half_e, float(e_c) + 0.8 * half_e),
             (float(n_c) - 0.8 * half_n, float(n_c) + 0.8 * half_n))
    st = area["study"]
    inc = np.arccos(sar_look[2, 2, 2])
    sar_half = (POINT_CROP_SHARE * st["rows"] * pixel_spacing_m / sar_cfg["azimuth_spacing_m"],
                POINT_CROP_SHARE * st["cols"] * pixel_spacing_m * np.sin(inc)
                / sar_cfg["range_spacing_m"])
    opt_half = (POINT_CROP_SHARE * st["rows"] * pixel_spacing_m / opt_cfg["gsd_m"],
                POINT_CROP_SHARE * st["cols"] * pixel_spacing_m / opt_cfg["gsd_m"])
    tie, chk = reference.select_points(city, sar, pb, sar_look[2, 2], opt_look, inner,
                                       n_tie=ref["tie_points"], n_check=ref["check_points"],
                                       noise_px=ref["point_noise_px"], seed=seed,
                                       sar_half_px=sar_half, opt_half_px=opt_half,
                                       zmax_map=zmax, exclude_buildings=plan.changed_buildings)
    del zmax
    timings["reference_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0

    s_off, s_az, s_enu = look_angles(sar.sensor_state(np.array((sar_shape[0] - 1) / 2))[0], lon, lat, h0)
    o_off, o_az, o_enu = look_angles(pb.position(0.0), lon, lat, h0)
    truth = {
        "area": area.get("name"), "seed": seed, "centre": {"lon": lon, "lat": lat},
        "mean_height_m": h0, "utm_epsg": epsg, "grid": grid.to_dict(),
        "height_range_m": list(h_range),
        "optical_rpc_bias_px": {"row": float(bias["row"]), "col": float(bias["col"])},
        "optical_rpc_bias_convention": (
            "pixels of the preprocessed optical image; row_true = row_rpc + row, col_true = "
            "col_rpc + col (the n0 / m0 the block adjustment must find)"),
        "optical_rpc_bias_raw_px": {"row": float(bias["row"] * f_row),
                                    "col": float(bias["col"] * f_col)},
        "pixel_spacing_m": pixel_spacing_m,
        "optical_rpc_fit": {"check_max_px": float(max(report.check.row_max_px,
                                                      report.check.col_max_px)),
                            "height_range_m": list(rpc_range)},
        "sar": {"shape": list(sar_shape), "off_nadir_deg": s_off, "look_azimuth_deg": s_az,
                "to_sensor_enu": list(map(float, s_enu)), "pass": sar_cfg["pass"],
                "incidence_deg": float(np.degrees(np.arccos(s_enu[2])))},
        "optical": {"shape": list(opt_shape), "off_nadir_deg": o_off, "look_azimuth_deg": o_az,
                    "to_sensor_enu": list(map(float, o_enu)), "pushbroom": pb.to_dict(),
                    "sun_azimuth_deg": sun_az, "sun_elevation_deg": sun_el},
        "city": {"buildings": len(city.buildings), "trees": int(len(city.trees)),
                 "dsm_shape": list(grid.shape)},
        "lidar_points": lidar.count, "timings_s": timings, "sar_speckle": speckle,
        "change": {**plan.to_dict(), "reference_epoch": E.REFERENCE_EPOCH,
                   "dates": {k: str(v.date) for k, v in eps.items()},
                   "leaf_on": {k: v.leaf_on for k, v in eps.items()},
                   "objects": {"sar": sar_stats, "optical": opt_stats},
                   "dsm_changed_fraction": changed["fraction"],
                   "dsm_change_threshold_m": CHANGE_THRESHOLD_M,
                   "excluded_from_evaluation": False,
                   "absent_sites": _absent_sites(city, plan)},
    }
    log.info("scene generated in %.1f s: %s", timings["total_s"], timings)
    return Scene(city, sar, amp, pb, dn, rpc, lidar, srtm, srtm_tr, tie, chk, truth)
