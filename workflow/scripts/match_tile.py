"""Rule match_tile: dense matching of one tile by the untiled rule's own entry point
(:func:`saropt.matching.files.match_files`) on the tile's windows of the images
(:func:`saropt.tiling.inputs.cut_tile_inputs`), every tile with the whole scene's height
step so that their hypotheses coincide. Outputs: the tile's height, disparity and valid
rasters (outer window) and its summary fragment."""


def main(snakemake):
    import logging
    from pathlib import Path

    from numba import set_num_threads

    from saropt.io.atomic import scratch_folder
    from saropt.io.tile_files import fail_once_if_asked, read_layout, tile_by_name
    from saropt.matching.files import match_files
    from saropt.tiling.inputs import cut_tile_inputs

    set_num_threads(max(int(snakemake.threads), 1))
    out, name = dict(snakemake.output), snakemake.wildcards.tile
    _, tiles, record = read_layout(snakemake.input.layout)
    tile = tile_by_name(tiles, name, path=snakemake.input.layout)
    fail_once_if_asked(name, Path(out["height"]).parent.parent / f".failed_once_{name}",
                       [out["height"]])
    inp = {k: v for k, v in snakemake.input.items() if k != "layout"}
    with scratch_folder(Path(out["height"]).parent, name) as tmp:
        files = cut_tile_inputs(inp, tile, snakemake.params.tiling, snakemake.params.cfg, tmp)
        logging.getLogger("match_tile").info("tile %s: core %s, outer %s", name, tile.core,
                                             tile.outer)
        match_files(files, out, cfg=snakemake.params.cfg, area=snakemake.params.area,
                    cost=snakemake.wildcards.cost, px_per_m=float(record["px_per_m"]))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
