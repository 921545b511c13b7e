"""``saropt adjust``: block adjustment of an optical RPC to the fixed SAR RPC from tie
points (paper 2.3, 3.4, Tables 3-4, Fig 15), :func:`saropt.adjustment.pair.adjust_pair` as
rule adjust_optical_rpc calls it."""

from __future__ import annotations

import argparse

from saropt.cli.common import (
    add_input_files,
    add_common_options,
    input_paths,
    output_paths,
    report,
    require_files,
    stage_config,
)

NAME = "adjust"
HELP = "adjust the optical RPC to the SAR RPC from SAR-optical tie points (Tables 3-4)"
SECTION = "adjustment"
#: output files, named as the workflow names them under results/{area}/adjustment/
OUTPUTS = {"rpc_json": "optical_adjusted.rpc.json", "rpb": "optical_adjusted.RPB",
           "table3": "table3_block_adjustment.csv", "table4": "table4_check_points.csv",
           "summary": "summary.json", "figure": "fig15_tie_point_residuals.png"}
#: (option, required, help) of the input files
INPUTS = (
    ("sar_rpc", True, "the SAR RPC (JSON in GDAL keys, .RPB, ...; e.g. fit-sar-rpc's)"),
    ("sar", True, "the SAR image (GeoTIFF)"),
    ("optical", True, "the optical image (GeoTIFF carrying its RPC)"),
    ("tie_points", True, "tie points (CSV: id, sar_row, sar_col, opt_row, opt_col[, height_m])"),
    ("check_points", True, "check points (CSV, same columns)"),
    ("lidar", False, "LiDAR (LAS / LAZ): the tie points' heights (height_source lidar)"),
    ("srtm", False, "SRTM-like DEM (GeoTIFF): heights where the LiDAR has none"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_input_files(parser, INPUTS)
    parser.add_argument("--mean-height-m", type=float, metavar="M",
                        help="the scene's mean height [m above the WGS84 ellipsoid] "
                             "(height_source mean)")
    add_common_options(parser, SECTION)


def run(args: argparse.Namespace) -> None:
    from saropt.adjustment.pair import adjust_pair

    inputs = input_paths(args, INPUTS)
    require_files(inputs)
    cfg = stage_config(args, SECTION)
    outputs = output_paths(args.out_dir, OUTPUTS)
    area = {} if args.mean_height_m is None else {"mean_height_m": args.mean_height_m}
    summary = adjust_pair({k: None if v is None else str(v) for k, v in inputs.items()},
                          outputs, cfg, area)
    report(summary, outputs)
