"""Rule reconstruct_tile: ground points of one tile (paper 3.5), unrounded, for the tiled
reconstruct merge (:func:`saropt.tiling.tile_points.reconstruct_tile_files`)."""


def main(snakemake):
    from saropt.tiling.tile_points import reconstruct_tile_files

    reconstruct_tile_files(dict(snakemake.input.items()), snakemake.output.points,
                           area=snakemake.params.area, cost=snakemake.wildcards.cost,
                           tile_name=snakemake.wildcards.tile)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
