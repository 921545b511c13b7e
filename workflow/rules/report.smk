# Every table of the paper: results/{area}/summary.json per area, results/tables.md for all,
# and one HTML page per table (results/tables/{id}.html) that `snakemake --report` shows in
# the page, each with its own caption (workflow/report/table_{id}.rst).

from saropt.summary_files import table_ids


# the report's landing page: the workflow, the study areas, how to read the report
report: "../report/workflow.rst"


#: the layout of the tables and the paper's numbers: relative to the working directory where
#: it is the repository (so a moved project plans nothing), else the workflow's own copy (a
#: run in another --directory, as the end-to-end tests do)
PAPER_TABLES = repo_file("resources/paper_tables.yaml")
#: the tables of that layout, by id
TABLE_IDS = table_ids(PAPER_TABLES)
#: the report category of each table: the paper's section (others under "Tables")
TABLE_CATEGORIES = {
    "realism": "3.1 Study areas",
    "table2": "3.2 SAR RPCs",
    "epipolar": "3.3 Epipolar curves",
    "table3": "3.4 Block adjustment",
    "table4": "3.4 Block adjustment",
    "matching": "3.5 Matching",
    "error_budget": "3.5 Matching",
    "table5": "3.5 Accuracy",
    "table6": "3.5 Accuracy",
}


rule summarize_area:
    input:
        unpack(summary_figures),
        parts=summary_parts,
    output:
        summary="results/{area}/summary.json",
        # seconds and peak memory of each stage: summary.json holds results only, so one
        # config gives a byte-identical summary.json
        runtime="results/{area}/runtime.json",
    params:
        code=library_code("summarize_area.py"),
        # which optional products the area has, and the tables not measured without them
        inputs=lambda wildcards: inputs_summary(AREA_CFG[wildcards.area]),
    log:
        "logs/{area}/report/summarize_area.log",
    threads: 1
    resources:
        mem_mb=500,
    script:
        "../scripts/summarize_area.py"


rule tables:
    input:
        summaries=expand("results/{area}/summary.json", area=AREAS),
        paper=PAPER_TABLES,
    output:
        tables=report(
            "results/tables.md",
            category="Tables",
            caption="../report/tables.rst",
        ),
        **{
            f"html_{tid}": report(
                f"results/tables/{tid}.html",
                category=TABLE_CATEGORIES.get(tid, "Tables"),
                subcategory="all areas, beside the paper",
                caption=f"../report/table_{tid}.rst",
            )
            for tid in TABLE_IDS
        },
    params:
        code=library_code("make_tables.py"),
        areas=AREAS,
    log:
        "logs/report/tables.log",
    threads: 1
    resources:
        mem_mb=500,
    script:
        "../scripts/make_tables.py"


# The real-data validation's tables (target validation, workflow/rules/validation.smk) as one
# page of the report: `snakemake --cores 2 validation_report`, then
# `snakemake --report report.html validation_report`. This file is read before
# validation.smk, so its names (S2P_CASES, rules.validation) are looked up when the job
# graph is built, in functions.
rule validation_tables:
    input:
        sar_rpc="results/validation/sar_rpc_real_orbits.csv",
        comparisons=lambda wildcards: expand(
            "results/validation/s2p_{case}/comparison.json", case=S2P_CASES
        ),
    output:
        html=report(
            "results/validation/tables.html",
            category="Validation (real data)",
            caption="../report/validation.rst",
        ),
    params:
        code=library_code("make_validation_tables.py"),
        cases=lambda wildcards: S2P_CASES,
    log:
        "logs/report/validation_tables.log",
    threads: 1
    resources:
        mem_mb=300,
    script:
        "../scripts/make_validation_tables.py"


rule validation_report:
    input:
        lambda wildcards: list(rules.validation.input),
        "results/validation/tables.html",
