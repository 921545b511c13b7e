"""``saropt evaluate``: a point cloud against a LiDAR reference (paper 3.5, Tables 5-6):
the SRTM filter (:func:`saropt.evaluation.filter_files.filter_srtm_files`, rule
filter_srtm), then the distances to the LiDAR's local planes of the original cloud, the
filtered cloud and SRTM (:func:`saropt.evaluation.files.evaluate_files`, rule evaluate)."""

from __future__ import annotations

import argparse
import logging

from saropt.cli.common import (
    add_input_files,
    add_common_options,
    cost_choices,
    input_paths,
    output_paths,
    report,
    require_files,
    stage_config,
)

log = logging.getLogger(__name__)

NAME = "evaluate"
HELP = "evaluate a point cloud against LiDAR, before and after the SRTM filter (Tables 5-6)"
SECTION = "evaluation"
#: output files, named as the workflow names them under results/{area}/evaluation/{cost}/
OUTPUTS = {"filtered": "filtered.laz", "accuracy": "accuracy.json",
           "distances": "distances.npz", "summary": "summary.json"}
#: (option, required, help) of the input files
INPUTS = (
    ("points", True, "the point cloud (LAS / LAZ in a projected CRS, e.g. reconstruct's points.laz)"),
    ("lidar", True, "the LiDAR reference (LAS / LAZ)"),
    ("srtm", True, "the SRTM-like DEM (GeoTIFF) of the filter and of the SRTM row"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_input_files(parser, INPUTS)
    parser.add_argument("--cost", default="census", choices=cost_choices(),
                        help="the cost of the cloud, written into the report "
                             "(default: %(default)s)")
    parser.add_argument("--lidar-crs", metavar="CRS",
                        help="CRS of a LiDAR file that declares none (e.g. EPSG:32632)")
    parser.add_argument("--threads", type=int, default=1, metavar="N",
                        help="threads of the kd-tree queries (default: %(default)s)")
    add_common_options(parser, SECTION)


def run(args: argparse.Namespace) -> None:
    from saropt.evaluation.files import evaluate_files
    from saropt.evaluation.filter_files import filter_srtm_files

    inputs = input_paths(args, INPUTS)
    require_files(inputs)
    cfg = stage_config(args, SECTION)
    outputs = output_paths(args.out_dir, OUTPUTS)
    counts = filter_srtm_files({"points": str(args.points), "srtm": str(args.srtm)},
                               {"filtered": outputs["filtered"]},
                               threshold_m=cfg["srtm_threshold_m"])
    log.info("SRTM filter (%.1f m): kept %d of %d points", cfg["srtm_threshold_m"],
             counts["kept"], counts["points"])
    area = {} if args.lidar_crs is None else {"lidar_crs": args.lidar_crs}
    summary = evaluate_files(
        {k: str(v) for k, v in dict(inputs, filtered=outputs["filtered"]).items()},
        {k: outputs[k] for k in ("accuracy", "distances", "summary")},
        cfg=cfg, area=area, cost=args.cost, workers=max(int(args.threads), 1),
        tmp_root=args.out_dir)
    report(summary, outputs)
