"""Rule error_budget: the matcher's error budget and accuracy-completeness curves against
the truth (:func:`saropt.evaluation.budget_files.error_budget_files`)."""


def main(snakemake):
    from saropt.evaluation.budget_files import error_budget_files

    error_budget_files(dict(snakemake.input.items()), dict(snakemake.output.items()),
                       costs=snakemake.params.costs)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
