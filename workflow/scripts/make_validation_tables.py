"""Rule validation_tables: the real-data validation's tables (SAR RPCs on real orbits, our
DSMs of s2p's cases against s2p's) as one HTML page for the report
(:func:`saropt.summary_files.write_validation_tables_files`)."""


def main(snakemake):
    from saropt.summary_files import write_validation_tables_files

    write_validation_tables_files({"sar_rpc": snakemake.input.sar_rpc,
                                   "comparisons": list(snakemake.input.comparisons)},
                                  {"html": snakemake.output.html},
                                  cases=list(snakemake.params.cases))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
