"""Rule match (paper 2.4, 3.5): semi-global matching of the SAR image against the optical
image along epipolar curves, one cost function (wildcards.cost) per job
(:func:`saropt.matching.files.match_files`)."""


def main(snakemake):
    from numba import set_num_threads

    from saropt.matching.files import match_files

    set_num_threads(max(int(snakemake.threads), 1))
    match_files(dict(snakemake.input), dict(snakemake.output), cfg=snakemake.params.cfg,
                area=snakemake.params.area, cost=snakemake.wildcards.cost,
                px_per_m=getattr(snakemake.params, "px_per_m", None))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
