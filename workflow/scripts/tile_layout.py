"""Rule tile_layout (checkpoint): cut the preprocessed SAR image into tiles
(:func:`saropt.tiling.plan.layout_files`); the per-tile jobs are listed from layout.json."""


def main(snakemake):
    from saropt.tiling.plan import layout_files

    layout_files(dict(snakemake.input), snakemake.output.layout, cfg=snakemake.params.cfg,
                 matching=snakemake.params.matching, area=snakemake.params.area)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
