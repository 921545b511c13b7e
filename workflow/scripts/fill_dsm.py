"""Rule fill_dsm: the gap-free DSM beside the measured one
(:func:`saropt.reconstruction.products.fill_dsm_files`)."""


def main(snakemake):
    from saropt.reconstruction.products import fill_dsm_files

    inp = snakemake.input
    fill_dsm_files({"dsm": inp.dsm, "points": inp.points, "srtm": inp.srtm},
                   {"dsm_filled": snakemake.output.dsm_filled},
                   max_distance_m=snakemake.params.max_distance_m)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
