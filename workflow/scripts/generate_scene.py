"""Rule generate_scene: a synthetic study area (paper 3.1, Table 1, Fig 7).

Builds the procedural city and renders it through the rigorous SAR and pushbroom models
(:func:`saropt.scene.generate.generate_area`), then writes the products a user would bring
(SAR GeoTIFF + TerraSAR-X annotation, optical GeoTIFF with biased vendor RPC, LiDAR LAZ,
SRTM-like DEM, tie / check points) and the truth (DSM, truth.json), and Fig 7.
"""


import logging
import resource

log = logging.getLogger(__name__)

#: TerraSAR-X annotation imaging-mode codes of the recipe's modes
MODE_CODES = {"spotlight": "SL", "staring_spotlight": "ST", "stripmap": "SM"}


def write_scene(scene, out: dict, area: dict) -> None:
    """Write the scene's files, consuming ``scene`` (its arrays are dropped once written).

    Order by memory: the images, points and Fig 7 first, then they go; the truth DSM; the
    LiDAR last, drawn twice chunk by chunk (exact bounds for the header, then the points),
    so it is never whole in memory; truth.json (with the peak RSS) at the end."""
    from saropt.io.atomic import write_json
    from saropt.io.dem import write_dem
    from saropt.io.las import open_point_writer
    from saropt.io.points import write_points
    from saropt.io.raster import write_raster
    from saropt.io.terrasarx import write_tsx_annotation
    from saropt.plots.scene import plot_scene_images
    from saropt.scene.reference import lidar_bounds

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
    city.ground = city.material = city.building = None
    scene.srtm_geoid = None
    e0, n0 = g.east0, g.north0
    extent = (e0, e0 + g.shape[1] * g.posting_m, n0 - g.shape[0] * g.posting_m, n0)
    plot_scene_images(out["figure"], scene.sar_amplitude, scene.optical_dn, scene.city.dsm,
                      title=f"{area.get('name', '')}: synthetic scene (cf. paper Figs 7-8)",
                      dsm_extent=extent)
    log.info("images, points and Fig 7 written")
    scene.sar_amplitude = scene.optical_dn = None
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


def main(snakemake) -> None:
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from numba import set_num_threads

    from saropt.scene.generate import generate_area
    from saropt.scene.recipe import check_area

    set_num_threads(max(int(snakemake.params.cfg.get("render_threads") or snakemake.threads), 1))
    area = dict(snakemake.params.area)
    check_area(area)
    spacing = float(snakemake.params.preprocess["pixel_spacing_m"])
    scene = generate_area(area, pixel_spacing_m=spacing)
    write_scene(scene, dict(snakemake.output), area)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
