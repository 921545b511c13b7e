"""Rule match (tiled): join the per-tile height, disparity and valid rasters and their
summaries (:func:`saropt.tiling.merge_match.merge_match_files`)."""


def main(snakemake):
    from saropt.tiling.merge_match import merge_match_files

    merge_match_files(dict(snakemake.input.items()), dict(snakemake.output.items()),
                      cost=snakemake.wildcards.cost,
                      tmpdir=getattr(getattr(snakemake, "resources", None), "tmpdir", None))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
