# Paper 3.5 (Tables 5-6, Figs 18-22): accuracy against LiDAR, with SRTM-based filtering.


rule filter_srtm:
    input:
        points="results/{area}/reconstruction/{cost}/points.laz",
        srtm=raw_product("srtm"),
    output:
        filtered="results/{area}/evaluation/{cost}/filtered.laz",
    params:
        code=library_code("filter_srtm.py"),
        area=area_cfg,
        cfg=config["evaluation"],
    log:
        "logs/{area}/evaluation/{cost}/filter_srtm.log",
    benchmark:
        "benchmarks/{area}/evaluation/{cost}/filter_srtm.tsv"
    threads: 1
    priority: PRIORITY_EVALUATION
    resources:
        # max RSS of filter_srtm.py, two streamed passes over 250 k-point chunks: 260-261 MB
        # at 1.5 Mpx, 263-267 MB at 6 Mpx: flat, 267 MB + 25 %
        mem_mb=340,
    script:
        "../scripts/filter_srtm.py"


rule bin_lidar:
    """The area's LiDAR binned once into the evaluation's ground blocks, for every cost's
    evaluate job (which bins it again only if the cloud's CRS is another); removed when they
    are done."""
    input:
        lidar=raw_product("lidar"),
    output:
        blocks=temp(directory("results/{area}/evaluation/lidar_blocks")),
    params:
        code=library_code("bin_lidar.py"),
        area=area_cfg,
        cfg=config["evaluation"],
    log:
        "logs/{area}/evaluation/bin_lidar.log",
    benchmark:
        "benchmarks/{area}/evaluation/bin_lidar.tsv"
    threads: 1
    priority: PRIORITY_LIDAR_BLOCKS
    resources:
        # the LiDAR streamed in chunks into the block files: as evaluate's binning pass
        mem_mb=470,
    script:
        "../scripts/bin_lidar.py"


rule evaluate:
    input:
        points="results/{area}/reconstruction/{cost}/points.laz",
        filtered="results/{area}/evaluation/{cost}/filtered.laz",
        lidar=raw_product("lidar"),
        lidar_blocks="results/{area}/evaluation/lidar_blocks",
        srtm=raw_product("srtm"),
    output:
        accuracy="results/{area}/evaluation/{cost}/accuracy.json",
        distances="results/{area}/evaluation/{cost}/distances.npz",
        summary="results/{area}/evaluation/{cost}/summary_part.json",
    params:
        code=library_code("evaluate.py"),
        area=area_cfg,
        cfg=config["evaluation"],
    log:
        "logs/{area}/evaluation/{cost}/evaluate.log",
    benchmark:
        "benchmarks/{area}/evaluation/{cost}/evaluate.tsv"
    threads: 1
    priority: PRIORITY_EVALUATION
    # blockwise: the LiDAR and both clouds binned into 250 m blocks, results reassembled from
    # disk (saropt.evaluation.stream): peak RSS 366-369 MB on Munich, 371-373 MB on a 4x
    # area: flat, 373 MB + 25 %
    resources:
        mem_mb=470,
    script:
        "../scripts/evaluate.py"


rule plot_evaluation:
    """Figs 17-22 of one area: clouds, histograms, points within 1 m, costs compared."""
    input:
        points=expand("results/{{area}}/reconstruction/{cost}/points.laz", cost=COSTS),
        distances=expand("results/{{area}}/evaluation/{cost}/distances.npz", cost=COSTS),
        accuracy=expand("results/{{area}}/evaluation/{cost}/accuracy.json", cost=COSTS),
    output:
        figures=report(
            directory("results/{area}/figures/evaluation"),
            patterns=["{name}.png"],
            category="3.5 Accuracy",
            caption="../report/evaluation.rst",
        ),
    params:
        code=library_code("plot_evaluation.py"),
        area=area_cfg,
        cfg=config["evaluation"],
        costs=COSTS,
    log:
        "logs/{area}/evaluation/plot_evaluation.log",
    threads: 1
    priority: PRIORITY_LONG_LEAVES
    resources:
        mem_mb=2000,
    script:
        "../scripts/plot_evaluation.py"


rule error_budget:
    """The matcher's error budget by class and the accuracy-completeness curve of its
    confidence against the truth (synthetic areas only: issue 26)."""
    input:
        unpack(error_budget_inputs),
    output:
        summary="results/{area}/evaluation/error_budget/summary_part.json",
        figure=report(
            "results/{area}/figures/accuracy_completeness.png",
            category="3.5 Accuracy",
            caption="../report/error_budget.rst",
        ),
    params:
        code=library_code("error_budget.py"),
        costs=COSTS,
    log:
        "logs/{area}/evaluation/error_budget.log",
    benchmark:
        "benchmarks/{area}/evaluation/error_budget.tsv"
    threads: 1
    priority: PRIORITY_LONG_LEAVES
    resources:
        mem_mb=1500,
    script:
        "../scripts/error_budget.py"
