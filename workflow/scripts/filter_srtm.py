"""Rule filter_srtm (paper 3.5): drop points more than srtm_threshold_m from SRTM, streamed
in chunks (:func:`saropt.evaluation.filter_files.filter_srtm_files`)."""


def main(snakemake):
    from saropt.evaluation.filter_files import filter_srtm_files
    from saropt.io.logs import setup_logging

    setup_logging(snakemake.log[0])
    filter_srtm_files({"points": snakemake.input.points, "srtm": snakemake.input.srtm},
                      {"filtered": snakemake.output.filtered},
                      threshold_m=snakemake.params.cfg["srtm_threshold_m"])


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
