"""Rule preprocess (paper 3.1): resample both images to pixel_spacing_m on the ground,
filter SAR speckle (non-local means on log amplitude), crop the study sub-scenes centred on
the area's centre, and carry the sensor models and the points along exactly
(:mod:`saropt.preprocess.resample`). Works on real products as on synthetic ones."""


import logging
import time


def run(inp: dict, out: dict, cfg: dict, area: dict) -> dict:
    from saropt.io.atomic import write_json
    from saropt.io.points import read_points, write_points
    from saropt.io.raster_strips import RowReader, RowWriter, raster_info
    from saropt.io.terrasarx import read_tsx_annotation, write_tsx_annotation
    from saropt.preprocess import resample as P
    from saropt.preprocess import strips as S

    t0 = time.perf_counter()
    spacing = float(cfg["pixel_spacing_m"])
    shape = (int(area["study"]["rows"]), int(area["study"]["cols"]))
    lon, lat = float(area["centre"]["lon"]), float(area["centre"]["lat"])
    h0 = float(area["mean_height_m"])
    sar_model, meta = read_tsx_annotation(inp["sar_annotation"])
    sar_meta = raster_info(inp["sar"])
    if tuple(sar_meta["shape"]) != tuple(sar_model.shape):
        raise P.InputError(f"image is {sar_meta['shape']} px, its annotation says "
                           f"{sar_model.shape}", path=inp["sar"], field="shape")
    opt_meta = raster_info(inp["optical"])
    rpc = opt_meta["rpc"]
    if rpc is None:
        raise P.InputError("the optical image carries no RPC metadata", path=inp["optical"],
                           field="RPC")
    sar_c = sar_model.project(lon, lat, h0)
    sar_grid = P.centred_grid(sar_c, P.sar_steps(sar_model, sar_c, spacing, h0), shape)
    P.check_inside(sar_grid, sar_model.shape, "SAR", inp["sar"])
    opt_c = rpc.project(lon, lat, h0)
    opt_grid = P.centred_grid(opt_c, P.optical_steps(rpc, opt_c, spacing, h0), shape)
    P.check_inside(opt_grid, opt_meta["shape"], "optical", inp["optical"])
    sar_new = P.resampled_sar_model(sar_model, sar_grid)
    rpc_new = P.resampled_rpc(rpc, opt_grid)
    tie = P.transform_points(read_points(inp["tie_points"]), sar_grid, opt_grid)
    chk = P.transform_points(read_points(inp["check_points"]), sar_grid, opt_grid)

    # both images by strips of whole output rows: the job holds a strip, not the area
    strip = S.strip_rows(shape[1])
    with RowReader(inp["sar"]) as sar_rows, \
            RowWriter(out["sar"], shape, "float32", tags={"UNITS": "amplitude DN"}) as sar_out:
        def amplitude_rows(k0, k1):
            return S.sar_amplitude_rows(sar_rows, sar_rows.shape, sar_grid, k0, k1)

        cv_before, cv_after = S.filter_sar_strips(
            amplitude_rows, shape, sar_out, speckle_filter=cfg["speckle_filter"],
            h=cfg["nlmeans_h"], patch_px=cfg["nlmeans_patch_px"],
            search_px=cfg["nlmeans_search_px"], rows_per_strip=strip)
    meta = {k: v for k, v in meta.items() if isinstance(v, (str, int, float))}
    meta["image_file"] = "sar.tif"
    write_tsx_annotation(out["sar_annotation"], sar_new, meta)
    dtype = opt_meta["dtype"] if opt_meta["dtype"][0] in "ui" else "float32"
    with RowReader(inp["optical"]) as opt_rows, \
            RowWriter(out["optical"], shape, dtype, rpc=rpc_new) as opt_out:
        S.resample_strips(opt_rows, opt_rows.shape, opt_grid, opt_out, dtype=dtype,
                          rows_per_strip=strip)
    write_points(out["tie_points"], tie)
    write_points(out["check_points"], chk)
    summary = {"preprocess": {
        "pixel_spacing_m": spacing, "shape": list(shape), "sar_grid": sar_grid.to_dict(),
        "optical_grid": opt_grid.to_dict(), "speckle_filter": cfg["speckle_filter"],
        "sar_cv_before_filter": cv_before, "sar_cv_after_filter": cv_after,
        "tie_points": len(tie), "check_points": len(chk),
        "seconds": time.perf_counter() - t0}}
    write_json(out["summary"], summary)
    logging.getLogger(__name__).info("preprocess: %s rows per strip, %s", strip, summary)
    return summary


def main(snakemake) -> None:
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    run(dict(snakemake.input), dict(snakemake.output), dict(snakemake.params.cfg),
        dict(snakemake.params.area))


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
