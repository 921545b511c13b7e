# Every table of the paper: results/{area}/summary.json per area and results/tables.md for all.


rule summarize_area:
    input:
        parts=summary_parts,
        figures="results/{area}/figures/evaluation",
        epipolar_figures="results/{area}/figures/epipolar",
    output:
        summary="results/{area}/summary.json",
        # seconds and peak memory of each stage: summary.json holds results only, so one
        # config gives a byte-identical summary.json
        runtime="results/{area}/runtime.json",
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
        paper=repo_file("resources/paper_tables.yaml"),
    output:
        tables=report(
            "results/tables.md",
            category="Tables",
            caption="../report/tables.rst",
        ),
    params:
        areas=AREAS,
    log:
        "logs/report/tables.log",
    threads: 1
    resources:
        mem_mb=500,
    script:
        "../scripts/make_tables.py"
