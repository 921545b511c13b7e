"""Rule tables: results/tables.md and one HTML page per table for the report, every paper
table for every area beside the paper's numbers
(:func:`saropt.summary_files.write_tables_files`)."""

#: prefix of the rule's HTML outputs: html_<table id>
HTML_PREFIX = "html_"


def main(snakemake):
    from saropt.summary_files import write_tables_files

    html = {name[len(HTML_PREFIX):]: path for name, path in snakemake.output.items()
            if name.startswith(HTML_PREFIX)}
    write_tables_files({"summaries": list(snakemake.input.summaries),
                        "paper": snakemake.input.paper},
                       {"tables": snakemake.output.tables, "html": html},
                       areas=list(snakemake.params.areas))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
