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


def refuse_optical_as_sar(path) -> None:
    """Stop with an :class:`InputError` naming ``--sar`` when the raster is tagged as an
    optical image (RPC_ROLE vendor or adjusted: preprocess's optical.tif, adjust's
    optical.vrt): --sar and --optical swapped."""
    import warnings

    import rasterio

    from saropt.errors import InputError
    from saropt.io.vrt import RPC_ROLE_ADJUSTED, RPC_ROLE_KEY, RPC_ROLE_VENDOR

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        try:
            with rasterio.open(path) as src:
                role = src.tags().get(RPC_ROLE_KEY)
        except rasterio.errors.RasterioIOError as exc:
            raise InputError(f"cannot read the raster ({exc})", path=path, field="--sar") from None
    if role in (RPC_ROLE_VENDOR, RPC_ROLE_ADJUSTED):
        raise InputError(f"tagged {RPC_ROLE_KEY}={role}: an optical image with its {role} RPC; "
                         "expected the SAR image (--sar and --optical swapped?)", path=path,
                         field="--sar")


def run(args: argparse.Namespace) -> None:
    from numba import set_num_threads

    from saropt.matching.files import match_files

    inputs = input_paths(args, INPUTS)
    require_files(inputs)
    refuse_optical_as_sar(inputs["sar"])
    cfg = stage_config(args, SECTION)
    names = dict(OUTPUTS, figure=FIGURE) if args.figure else OUTPUTS
    outputs = output_paths(args.out_dir, names)
    area = {} if args.mean_height_m is None else {"mean_height_m": args.mean_height_m}
    set_num_threads(max(int(args.threads), 1))
    summary = match_files({k: str(v) for k, v in inputs.items() if v is not None}, outputs,
                          cfg=cfg, area=area, cost=args.cost)
    report(summary, outputs)
