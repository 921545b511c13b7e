"""``saropt match``: semi-global matching of a SAR image against an optical image along
epipolar curves, one cost (paper 2.4, 3.5), :func:`saropt.matching.files.match_files` as
rule match calls it (the whole image in one job; the workflow's tiles are a scheduling
choice, not another result)."""

from __future__ import annotations

import argparse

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

NAME = "match"
HELP = "match a SAR-optical pair along epipolar curves (SGM; MI, Census, ...)"
SECTION = "matching"
#: output files, named as the workflow names them under results/{area}/matching/{cost}/
OUTPUTS = {"height": "height.tif", "disparity": "disparity.tif", "valid": "valid.tif",
           "summary": "summary.json"}
#: the figure's name when --figure is given
FIGURE = "height_map.png"
#: (option, required, help) of the input files
INPUTS = (
    ("sar", True, "the SAR image (GeoTIFF), the reference frame of the height map"),
    ("optical", True, "the optical image (GeoTIFF)"),
    ("sar_rpc", True, "the SAR RPC (e.g. fit-sar-rpc's sar.rpc.json)"),
    ("optical_rpc", True, "the optical RPC (e.g. adjust's optical_adjusted.rpc.json)"),
    ("srtm", False, "SRTM-like DEM: the per-pixel search centre (height_source srtm)"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_input_files(parser, INPUTS)
    parser.add_argument("--cost", default="census", choices=cost_choices(),
                        help="the matching cost (default: %(default)s)")
    parser.add_argument("--mean-height-m", type=float, metavar="M",
                        help="the scene's mean height [m above the WGS84 ellipsoid]: the "
                             "search centre with height_source mean (default: the DEM's mean)")
    parser.add_argument("--figure", action="store_true",
                        help=f"also plot the height map ({FIGURE})")
    parser.add_argument("--threads", type=int, default=1, metavar="N",
                        help="numba threads of the SGM kernels (default: %(default)s)")
    add_common_options(parser, SECTION)


def run(args: argparse.Namespace) -> None:
    from numba import set_num_threads

    from saropt.matching.files import match_files

    inputs = input_paths(args, INPUTS)
    require_files(inputs)
    cfg = stage_config(args, SECTION)
    names = dict(OUTPUTS, figure=FIGURE) if args.figure else OUTPUTS
    outputs = output_paths(args.out_dir, names)
    area = {} if args.mean_height_m is None else {"mean_height_m": args.mean_height_m}
    set_num_threads(max(int(args.threads), 1))
    summary = match_files({k: str(v) for k, v in inputs.items() if v is not None}, outputs,
                          cfg=cfg, area=area, cost=args.cost)
    report(summary, outputs)
