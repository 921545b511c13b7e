# Every table of the paper: results/{area}/summary.json per area and results/tables.md for all.


rule summarize_area:
    input:
        parts=summary_parts,
        figures="results/{area}/figures/evaluation",
        epipolar_figures="results/{area}/figures/epipolar",
    output:
        summary="results/{area}/summary.json",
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
    output:
        tables=report(
            "results/tables.md",
            category="Tables",
            caption="../report/tables.rst",
        ),
    params:
        areas=AREAS,
        paper=str(Path(workflow.basedir) / "resources" / "paper_tables.yaml"),
    log:
        "logs/report/tables.log",
    threads: 1
    resources:
        mem_mb=500,
    script:
        "../scripts/make_tables.py"
