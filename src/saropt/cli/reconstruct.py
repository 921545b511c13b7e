"""``saropt reconstruct``: ground points and a DSM from a SAR height map (paper 3.5, Fig 17),
:func:`saropt.reconstruction.files.reconstruct_files` as rule reconstruct calls it."""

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

NAME = "reconstruct"
HELP = "point cloud (LAZ, UTM) and DSM (GeoTIFF) from match's height map (Fig 17)"
SECTION = "reconstruction"
#: output files, named as the workflow names them under results/{area}/reconstruction/{cost}/
OUTPUTS = {"points": "points.laz", "dsm": "dsm.tif", "summary": "summary.json"}
#: (option, required, help) of the input files
INPUTS = (
    ("height", True, "match's height.tif (SAR geometry, m above the WGS84 ellipsoid)"),
    ("valid", True, "match's valid.tif"),
    ("sar_rpc", True, "the SAR RPC the height map was matched with"),
    ("optical_rpc", True, "the optical RPC it was matched with (the two-ray check)"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_input_files(parser, INPUTS)
    parser.add_argument("--cost", default="census", choices=cost_choices(),
                        help="the cost the height map was matched with, written into the "
                             "outputs (default: %(default)s)")
    parser.add_argument("--utm-epsg", type=int, metavar="EPSG",
                        help="the cloud's UTM CRS (default: the zone of the scene's centre)")
    add_common_options(parser, SECTION)


def run(args: argparse.Namespace) -> None:
    from saropt.reconstruction.files import reconstruct_files

    inputs = input_paths(args, INPUTS)
    require_files(inputs)
    cfg = stage_config(args, SECTION)
    outputs = output_paths(args.out_dir, OUTPUTS)
    area = {} if args.utm_epsg is None else {"utm_epsg": args.utm_epsg}
    summary = reconstruct_files({k: str(v) for k, v in inputs.items()}, outputs, cfg=cfg,
                                area=area, cost=args.cost)
    report(summary, outputs)
