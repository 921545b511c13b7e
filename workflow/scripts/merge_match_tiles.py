"""Rule match (tiled): join the per-tile height, disparity and valid rasters and their
summaries (:func:`saropt.tiling.merge_match.merge_match_files`)."""


def main(snakemake):
    from saropt.io.logs import setup_logging
    from saropt.tiling.merge_match import merge_match_files

    setup_logging(snakemake.log[0])
    merge_match_files(dict(snakemake.input.items()), dict(snakemake.output.items()),
                      cost=snakemake.wildcards.cost,
                      tmpdir=getattr(getattr(snakemake, "resources", None), "tmpdir", None))


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
