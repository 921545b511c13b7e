"""A synthetic study area from its area config to files (paper 3.1, Table 1, Fig 7): the
entry point of rule generate_scene.

:func:`generate_scene_files` checks the area (:func:`saropt.scene.recipe.check_area`), builds
the procedural city and renders it through the rigorous SAR and pushbroom models
(:func:`saropt.scene.generate.generate_area`), then :func:`write_scene` writes the products a
user would bring (SAR GeoTIFF + TerraSAR-X annotation, optical GeoTIFF with biased vendor RPC,
LiDAR LAZ, SRTM-like DEM, tie / check points) and the truth (DSM, truth.json), and Fig 7.

The renderers' numba kernels run on the caller's numba thread count (the rule sets it).
"""

from __future__ import annotations

import logging
import resource

from saropt.io.atomic import write_json
from saropt.io.dem import write_dem
from saropt.io.las import open_point_writer
from saropt.io.points import write_points
from saropt.io.raster import write_raster
from saropt.io.terrasarx import write_tsx_annotation
from saropt.plots.scene import plot_scene_images
from saropt.scene.generate import Scene, generate_area
from saropt.scene.recipe import check_area
from saropt.scene.reference import lidar_bounds

log = logging.getLogger(__name__)

#: TerraSAR-X annotation imaging-mode codes of the recipe's modes
MODE_CODES = {"spotlight": "SL", "staring_spotlight": "ST", "stripmap": "SM"}


def generate_scene_files(area: dict, outputs: dict, *, pixel_spacing_m: float) -> None:
    """Generate the synthetic area ``area`` and write its files.

    Parameters
    ----------
    area : the area config (``kind: synthetic``; validated against the area schema). It is
        copied, not changed.
    outputs : paths ``sar``, ``sar_annotation``, ``optical``, ``lidar``, ``srtm``,
        ``tie_points``, ``check_points``, ``truth_dsm``, ``truth``, ``figure`` (see
        :func:`write_scene`).
    pixel_spacing_m : the preprocessing's ground spacing [m]: with the study size in
        pixels it sets the ground extent rendered, the LiDAR box and the optical bias as
        delivered (truth.json records it).

    Raises
    ------
    saropt.errors.ConfigError
        the area cannot be generated (names the field).
    """
    area = dict(area)
    check_area(area)
    scene = generate_area(area, pixel_spacing_m=float(pixel_spacing_m))
    write_scene(scene, dict(outputs), area)


def write_scene(scene: Scene, out: dict, area: dict) -> None:
    """Write the scene's files, consuming ``scene`` (its arrays are dropped once written).

    Order by memory: the images, points and Fig 7 first, then they go; the truth DSM; the
    LiDAR last, drawn twice chunk by chunk (exact bounds for the header, then the points),
    so it is never whole in memory; truth.json (with the peak RSS) at the end.

    Parameters
    ----------
    scene : :class:`saropt.scene.generate.Scene` of :func:`generate_area`; its city's
        ``ground`` / ``material`` / ``building`` and the scene's ``srtm_geoid``,
        ``sar_amplitude`` and ``optical_dn`` are set to None on the way.
    out : paths ``sar`` (amplitude DN, float GeoTIFF), ``sar_annotation`` (TerraSAR-X XML),
        ``optical`` (DN with the biased vendor RPC), ``srtm`` (EGM96 heights), ``tie_points``
        and ``check_points`` (CSV), ``figure`` (Fig 7, PNG), ``truth_dsm`` (ellipsoidal
        heights on the UTM grid), ``lidar`` (LAZ, UTM), ``truth`` (JSON).
    area : the area config (``name``, ``sar.mode``, ``sar.pass``, ``mean_height_m``).
    """
    g = scene.city.grid
    write_raster(out["sar"], scene.sar_amplitude, tags={"UNITS": "amplitude DN"})
    write_tsx_annotation(out["sar_annotation"], scene.sar_model, {
        "imaging_mode": MODE_CODES[area["sar"]["mode"]], "scene_id": f"saropt-{area.get('name')}",
        "orbit_direction": area["sar"]["pass"].upper(), "image_file": "sar.tif",
        "scene_average_height_m": float(area["mean_height_m"])})
    write_raster(out["optical"], scene.optical_dn, rpc=scene.optical_rpc, tags={"BITS": "11"})
    write_dem(out["srtm"], scene.srtm_geoid, scene.srtm_transform, vertical_datum="egm96")
    write_points(out["tie_points"], scene.tie)
    write_points(out["check_points"], scene.check)
    # from here on only the images (Fig 7) and the DSM (Fig 7, truth DSM, LiDAR heights)
    city = scene.city
    # written: dropped to free their memory (the scene is consumed, see above)
    city.ground = city.material = city.building = None  # type: ignore[assignment]
    scene.srtm_geoid = None  # type: ignore[assignment]
    e0, n0 = g.east0, g.north0
    extent = (e0, e0 + g.shape[1] * g.posting_m, n0 - g.shape[0] * g.posting_m, n0)
    plot_scene_images(out["figure"], scene.sar_amplitude, scene.optical_dn, scene.city.dsm,
                      title=f"{area.get('name', '')}: synthetic scene (cf. paper Figs 7-8)",
                      dsm_extent=extent)
    log.info("images, points and Fig 7 written")
    scene.sar_amplitude = scene.optical_dn = None  # type: ignore[assignment]  # dropped, as above
    write_dem(out["truth_dsm"], city.dsm, g.transform, vertical_datum="ellipsoid", crs=g.epsg)
    log.info("truth DSM written")
    lo, hi, count = lidar_bounds(scene.lidar_chunks())
    log.info("LiDAR bounds of %d points", count)
    with open_point_writer(out["lidar"], mins=lo, maxs=hi, epsg=g.epsg) as lidar:
        for xyz in scene.lidar_chunks():
            lidar.write(xyz)
    log.info("LiDAR: %d points written in chunks", count)
    truth = dict(scene.truth)
    truth["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    write_json(out["truth"], truth)
