"""``saropt fit-sar-rpc``: terrain-independent RPCs of a SAR image (TerraSAR-X, Sentinel-1
StripMap, SICD, ICEYE SLC; paper 2.1, 3.2, Table 2),
:func:`saropt.sensors.rpcfit_files.fit_sar_rpc_files` as rule fit_sar_rpc calls it."""

from __future__ import annotations

import argparse
from pathlib import Path

from saropt.cli.common import (
    add_common_options,
    output_paths,
    report,
    require_files,
    stage_config,
)

NAME = "fit-sar-rpc"
HELP = "fit an RPC00B to a SAR product's range-Doppler model (Table 2)"
SECTION = "sar_rpc"
#: output files, named as the workflow names them under results/{area}/sar_rpc/
OUTPUTS = {"rpc_json": "sar.rpc.json", "rpb": "sar.RPB", "table2": "table2_rpc_fit.csv",
           "summary": "summary.json"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("annotation", type=Path,
                        help="the SAR product's annotation with orbit and timing: TerraSAR-X L1B "
                             "XML, Sentinel-1 StripMap SLC annotation XML, SICD (NITF or "
                             "XML) or ICEYE SLC HDF5")
    parser.add_argument("--mean-height-m", type=float, metavar="M",
                        help="the scene's mean height [m above the WGS84 ellipsoid]; the "
                             "VGCP cube spans it + [height_min_m, height_max_m] (default: "
                             "the annotation's scene average height)")
    add_common_options(parser, SECTION)


def run(args: argparse.Namespace) -> None:
    from saropt.sensors.rpcfit_files import fit_sar_rpc_files

    require_files({"annotation": args.annotation}, positional=("annotation",))
    cfg = stage_config(args, SECTION)
    outputs = output_paths(args.out_dir, OUTPUTS)
    area = {} if args.mean_height_m is None else {"mean_height_m": args.mean_height_m}
    summary = fit_sar_rpc_files({"annotation": str(args.annotation)}, outputs, cfg=cfg,
                                area=area)
    report(summary, outputs)
