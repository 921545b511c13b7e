# Paper 3.5 (Tables 5-6, Figs 18-22): accuracy against LiDAR, with SRTM-based filtering.


rule filter_srtm:
    input:
        points="results/{area}/reconstruction/{cost}/points.laz",
        srtm=raw_product("srtm"),
    output:
        filtered="results/{area}/evaluation/{cost}/filtered.laz",
    params:
        area=area_cfg,
        cfg=config["evaluation"],
    log:
        "logs/{area}/evaluation/{cost}/filter_srtm.log",
    threads: 1
    resources:
        mem_mb=1500,
    script:
        "../scripts/filter_srtm.py"


rule evaluate:
    input:
        points="results/{area}/reconstruction/{cost}/points.laz",
        filtered="results/{area}/evaluation/{cost}/filtered.laz",
        lidar=raw_product("lidar"),
        srtm=raw_product("srtm"),
    output:
        accuracy="results/{area}/evaluation/{cost}/accuracy.json",
        distances="results/{area}/evaluation/{cost}/distances.npz",
        summary="results/{area}/evaluation/{cost}/summary_part.json",
    params:
        area=area_cfg,
        cfg=config["evaluation"],
    log:
        "logs/{area}/evaluation/{cost}/evaluate.log",
    benchmark:
        "benchmarks/{area}/evaluation/{cost}/evaluate.tsv"
    threads: 1
    # blockwise over a binned LiDAR: peak RSS measured 0.46 GB on Munich (10 M LiDAR points,
    # was 1.7 GB), 0.86 GB on a 4x area (40 M, was 5.9 GB; benchmarks/evaluate_4x.py); what
    # still grows is the reconstructed cloud's arrays, ~0.2 kB per reconstructed point
    resources:
        mem_mb=1200,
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
        area=area_cfg,
        cfg=config["evaluation"],
        costs=COSTS,
    log:
        "logs/{area}/evaluation/plot_evaluation.log",
    threads: 1
    resources:
        mem_mb=2000,
    script:
        "../scripts/plot_evaluation.py"
