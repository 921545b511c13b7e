"""Rule plot_evaluation: Figs 17-22 of one area (paper 3.5), one PNG each, in a folder
(:func:`saropt.plots.evaluation_files.plot_evaluation_files`)."""


def main(snakemake):
    from saropt.plots.evaluation_files import plot_evaluation_files

    plot_evaluation_files({"distances": list(snakemake.input.distances),
                           "accuracy": list(snakemake.input.accuracy)},
                          {"figures": snakemake.output.figures},
                          costs=list(snakemake.params.costs),
                          near_threshold_m=snakemake.params.cfg["near_threshold_m"])


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
