"""Rule scene_truth: the optical image in the preprocessed SAR geometry through the truth
DSM (what a perfect matcher would see), the mask of what both sensors see, the truth height
per SAR pixel; correlation and mutual information of the pair (the scene part of the
summary) and Fig 8."""


import json
import logging


def run(inp: dict, out: dict, area: dict) -> dict:
    import numpy as np

    from saropt.io.atomic import write_json
    from saropt.io.dem import read_dem
    from saropt.io.raster import read_raster, write_raster
    from saropt.io.terrasarx import read_tsx_annotation
    from saropt.plots.scene import plot_pair_in_sar
    from saropt.scene.geometry import GridSpec
    from saropt.scene.preprocess import speckle_cv
    from saropt.scene.truth import optical_in_sar, pair_statistics
    from saropt.sensors.bias import BiasCorrectedModel, ImageBias

    truth = json.loads(open(inp["truth"]).read())
    sar_model, _ = read_tsx_annotation(inp["sar_annotation"])
    sar, _ = read_raster(inp["sar"])
    opt, opt_meta = read_raster(inp["optical"])
    b = truth["optical_rpc_bias_px"]
    opt_true = BiasCorrectedModel(opt_meta["rpc"], ImageBias.shift(b["row"], b["col"]))
    dem = read_dem(inp["truth_dsm"])
    grid = GridSpec(**{k: (tuple(v) if k == "shape" else v) for k, v in truth["grid"].items()})
    dsm, _ = read_raster(inp["truth_dsm"])
    img, mask, height, crossings = optical_in_sar(dsm, grid, sar_model, opt_true, opt,
                                       np.array(truth["sar"]["to_sensor_enu"]),
                                       np.array(truth["optical"]["to_sensor_enu"]))
    del dem
    write_raster(out["coregistered"], np.stack([img, mask.astype(np.float32), height,
                                                crossings.astype(np.float32)]),
                 nodata=float("nan"), tags={"BAND_1": "optical grey value in SAR geometry",
                                            "BAND_2": "seen by both sensors (1) or not (0)",
                                            "BAND_3": "truth height [m ellipsoidal]",
                                            "BAND_4": "surface crossings of the pixel's "
                                                      "range-Doppler locus (> 1: layover)"})
    stats = pair_statistics(sar, img, mask)
    hit = np.isfinite(height)
    stats.update({
        "both_visible_fraction": float(mask.mean()),
        "imaged_fraction": float(hit.mean()),
        "layover_fraction": float((crossings > 1).mean()),
        "sar_cv_preprocessed": speckle_cv(sar),
        "sar_single_look_cv_homogeneous": truth.get("sar_speckle", {}).get("homogeneous_cv"),
        "real_urban_pairs": {"correlation": [0.09, 0.25], "mutual_information_bits": [0.05, 0.16]},
        "generation_seconds": truth.get("timings_s", {}).get("total_s"),
        "generation_peak_memory_mb": truth.get("peak_memory_mb"),
        "optical_rpc_fit_check_max_px": truth.get("optical_rpc_fit", {}).get("check_max_px"),
        "optical_rpc_bias_px": b,
        "sar_incidence_deg": truth["sar"].get("incidence_deg"),
        "optical_off_nadir_deg": truth["optical"].get("off_nadir_deg"),
    })
    write_json(out["summary"], {"scene": stats})
    plot_pair_in_sar(out["figure"], sar, img, mask, height,
                     title=f"{area.get('name', '')}: pair in SAR geometry, correlation "
                           f"{stats['correlation'] or float('nan'):.3f}, MI "
                           f"{stats['mutual_information_bits'] or float('nan'):.3f} bits")
    logging.getLogger(__name__).info("scene truth: %s", stats)
    return stats


def main(snakemake) -> None:
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from numba import set_num_threads

    set_num_threads(max(int(snakemake.threads), 1))
    run(dict(snakemake.input), dict(snakemake.output), dict(snakemake.params.area))


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
