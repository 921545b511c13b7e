"""Rule reconstruct (tiled): join the per-tile point clouds into the LAZ, grid the DSM,
summarise (:func:`saropt.tiling.merge_reconstruct.merge_reconstruct_files`)."""


def main(snakemake):
    from saropt.tiling.merge_reconstruct import merge_reconstruct_files

    merge_reconstruct_files(dict(snakemake.input.items()), dict(snakemake.output.items()),
                            cfg=snakemake.params.cfg, cost=snakemake.wildcards.cost,
                            tmpdir=getattr(getattr(snakemake, "resources", None), "tmpdir", None))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
