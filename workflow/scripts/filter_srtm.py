"""Rule filter_srtm (paper 3.5): drop points more than srtm_threshold_m from SRTM, streamed
in chunks (:func:`saropt.evaluation.filter_files.filter_srtm_files`)."""


def main(snakemake):
    from saropt.evaluation.filter_files import filter_srtm_files

    filter_srtm_files({"points": snakemake.input.points, "srtm": snakemake.input.srtm},
                      {"filtered": snakemake.output.filtered},
                      threshold_m=snakemake.params.cfg["srtm_threshold_m"])


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
