"""The preprocessing from files to files (paper 3.1): the entry point of rule preprocess.

:func:`preprocess_pair` resamples both images to ``pixel_spacing_m`` on the ground, filters
the SAR speckle (non-local means on the log amplitude), crops the study sub-scenes centred on
the area's centre, and carries the sensor models and the points along exactly
(:mod:`saropt.preprocess.resample`). Both images go by strips of whole output rows
(:mod:`saropt.preprocess.strips`): the job holds a strip, not the area. Works on real
products as on synthetic ones.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from saropt.errors import InputError
from saropt.io.atomic import write_json
from saropt.io.points import no_points, read_points, write_points
from saropt.io.raster_strips import RowReader, RowWriter, raster_info
from saropt.io.sar_products import open_sar_rows, read_sar_product, sar_image_shape
from saropt.io.terrasarx import write_tsx_annotation
from saropt.io.vrt import RPC_ROLE_KEY, RPC_ROLE_VENDOR
from saropt.preprocess import resample as P
from saropt.preprocess import strips as S
from saropt.preprocess.content import ContentTally, ImageContent, check_content, image_content

log = logging.getLogger(__name__)

#: tags of the preprocessed optical image: its RPC is the vendor's (biased), superseded by
#: the adjusted one, which adjustment/optical.vrt carries over these same pixels
VENDOR_RPC_TAGS = {
    RPC_ROLE_KEY: RPC_ROLE_VENDOR,
    "RPC_NOTE": "vendor RPC, resampled to this image: biased (not block-adjusted); for "
                "orthorectification use ../adjustment/optical.vrt (the adjusted RPC)",
}


def preprocess_pair(inputs: dict, outputs: dict, *, area: dict, cfg: dict) -> dict:
    """Preprocess one SAR-optical pair from files to files; returns the summary.

    Parameters
    ----------
    inputs : paths ``sar`` (amplitude or complex GeoTIFF; or the SICD NITF), ``sar_annotation``
        (TerraSAR-X XML or SICD: :mod:`saropt.io.sar_products`), ``optical`` (GeoTIFF with RPC metadata), ``tie_points``, ``check_points`` (CSV,
        pixel coordinates of the raw images; either may be missing or empty: an area
        without them, whose outputs then hold no point).
    outputs : paths ``sar`` (filtered amplitude, float32), ``sar_annotation`` (the model of
        the resampled image), ``optical`` (the raw dtype when integer, else float32, with the
        resampled RPC), ``tie_points``, ``check_points`` (in the new images' pixels),
        ``summary`` (JSON ``{"preprocess": {...}}``).
    area : the area config: ``study.rows`` / ``study.cols`` (output shape [px]),
        ``centre.lon`` / ``centre.lat`` [deg] and ``mean_height_m`` (the crop centre).
    cfg : the ``preprocess`` config: ``pixel_spacing_m`` [m], ``speckle_filter``,
        ``nlmeans_h``, ``nlmeans_patch_px``, ``nlmeans_search_px``.

    Returns
    -------
    dict
        ``{"preprocess": {...}}`` as written to ``outputs["summary"]``: spacing, shape, both
        grids, the SAR speckle CV before / after the filter, point counts, seconds.

    Raises
    ------
    saropt.errors.InputError
        the SAR image disagrees with its annotation, the optical image has no RPC, or a
        sub-scene reaches outside its raw image.
    """
    t0 = time.perf_counter()
    spacing = float(cfg["pixel_spacing_m"])
    shape = (int(area["study"]["rows"]), int(area["study"]["cols"]))
    lon, lat = float(area["centre"]["lon"]), float(area["centre"]["lat"])
    h0 = float(area["mean_height_m"])
    sar_model, meta = read_sar_product(inputs["sar_annotation"])
    sar_shape = sar_image_shape(inputs["sar"], meta)
    if tuple(sar_shape) != tuple(sar_model.shape):
        raise InputError(f"image is {sar_shape} px, its annotation says "
                         f"{sar_model.shape}", path=inputs["sar"], field="shape")
    opt_meta = raster_info(inputs["optical"])
    rpc = opt_meta["rpc"]
    if rpc is None:
        raise InputError("the optical image carries no RPC metadata", path=inputs["optical"],
                         field="RPC")
    sar_c = sar_model.project(lon, lat, h0)
    sar_grid = P.centred_grid(sar_c, P.sar_steps(sar_model, sar_c, spacing, h0), shape)
    P.check_inside(sar_grid, sar_model.shape, "SAR", inputs["sar"])
    opt_c = rpc.project(lon, lat, h0)
    opt_grid = P.centred_grid(opt_c, P.optical_steps(rpc, opt_c, spacing, h0), shape)
    P.check_inside(opt_grid, opt_meta["shape"], "optical", inputs["optical"])
    sar_new = P.resampled_sar_model(sar_model, sar_grid)
    rpc_new = P.resampled_rpc(rpc, opt_grid)
    tie = P.transform_points(_some_points(inputs.get("tie_points"), "tie"), sar_grid, opt_grid)
    chk = P.transform_points(_some_points(inputs.get("check_points"), "check"), sar_grid,
                             opt_grid)

    # both images by strips of whole output rows: the job holds a strip, not the area
    strip = S.strip_rows(shape[1])
    with open_sar_rows(inputs["sar"], meta) as sar_rows, \
            RowWriter(outputs["sar"], shape, "float32", tags={"UNITS": "amplitude DN"}) as sar_out:
        sar_tally = ContentTally(shape, positive=True)  # the amplitude before the filter

        def amplitude_rows(k0, k1):
            rows = S.sar_amplitude_rows(sar_rows, sar_rows.shape, sar_grid, k0, k1)
            sar_tally.add(rows, k0)
            return rows

        cv_before, cv_after = S.filter_sar_strips(
            amplitude_rows, shape, sar_out, speckle_filter=cfg["speckle_filter"],
            h=cfg["nlmeans_h"], patch_px=cfg["nlmeans_patch_px"],
            search_px=cfg["nlmeans_search_px"], rows_per_strip=strip)
    meta_format, sarpy_check = meta["format"], meta.get("sarpy_check")
    meta = {k: v for k, v in meta.items() if isinstance(v, (str, int, float))}
    meta["image_file"] = "sar.tif"
    write_tsx_annotation(outputs["sar_annotation"], sar_new, meta)
    dtype = opt_meta["dtype"] if opt_meta["dtype"][0] in "ui" else "float32"
    with RowReader(inputs["optical"]) as opt_rows, \
            RowWriter(outputs["optical"], shape, dtype, rpc=rpc_new,
                      tags=VENDOR_RPC_TAGS) as opt_out:
        S.resample_strips(opt_rows, opt_rows.shape, opt_grid, opt_out, dtype=dtype,
                          rows_per_strip=strip)
    _check_content(inputs, outputs, sar_tally.content())
    write_points(outputs["tie_points"], tie)
    write_points(outputs["check_points"], chk)
    summary = {"preprocess": {
        "pixel_spacing_m": spacing, "shape": list(shape), "sar_grid": sar_grid.to_dict(),
        "optical_grid": opt_grid.to_dict(), "speckle_filter": cfg["speckle_filter"],
        "sar_cv_before_filter": cv_before, "sar_cv_after_filter": cv_after,
        "tie_points": len(tie), "check_points": len(chk), "sar_format": meta_format,
        **({"sicd_sarpy_check": sarpy_check} if sarpy_check else {}),
        "seconds": time.perf_counter() - t0}}
    write_json(outputs["summary"], summary)
    log.info("preprocess: %s rows per strip, %s", strip, summary)
    return summary


def _some_points(path, what: str):
    """The user's point file, refused when it holds no point (a header only); an area
    without one (``path`` empty: products.tie_points / check_points left out) gets a table
    of no point, which the adjustment reads as "none given"."""
    if not path:
        log.info("no %s points given: the preprocessed file holds none", what)
        return no_points()
    points = read_points(path)
    if len(points) == 0:
        raise InputError(f"no {what} point (a header only); expected at least one row", path=path)
    return points


def _check_content(inputs: dict, outputs: dict, sar: ImageContent) -> None:
    """Refuse a blank, constant or mostly-nodata sub-scene of either image (the SAR as
    resampled, before the speckle filter), removing what this call wrote: nothing
    half-made is left looking like a result."""
    try:
        check_content(sar, what="SAR amplitude", source=inputs["sar"], positive=True)
        check_content(image_content(outputs["optical"], positive=False), what="optical",
                      source=inputs["optical"], positive=False)
    except InputError:
        for key in ("sar", "sar_annotation", "optical"):
            Path(outputs[key]).unlink(missing_ok=True)
        raise
