# Paper 2.3, 3.4 (Tables 3-4, Figs 15-16): RPC block adjustment of the optical image to the SAR.


rule adjust_optical_rpc:
    input:
        # truth_dsm / truth.json of synthetic areas: truth.json's injected bias is reported
        # beside the estimate (the adjustment itself never reads it)
        unpack(truth_inputs),
        sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
        sar="results/{area}/preprocess/sar.tif",
        optical="results/{area}/preprocess/optical.tif",
        tie_points="results/{area}/preprocess/tie_points.csv",
        check_points="results/{area}/preprocess/check_points.csv",
        # optional for a real area: without it, heights from the DEM (saropt.area_products)
        lidar=raw_product("lidar", optional=True),
        srtm=raw_product("srtm"),
    output:
        rpc_json="results/{area}/adjustment/optical_adjusted.rpc.json",
        rpb="results/{area}/adjustment/optical_adjusted.RPB",
        # the preprocessed optical image with the adjusted RPC (its own RPC is the vendor's)
        vrt="results/{area}/adjustment/optical.vrt",
        table3=report(
            "results/{area}/adjustment/table3_block_adjustment.csv",
            category="3.4 Block adjustment",
            caption="../report/table3.rst",
        ),
        table4=report(
            "results/{area}/adjustment/table4_check_points.csv",
            category="3.4 Block adjustment",
            caption="../report/table4.rst",
        ),
        summary="results/{area}/adjustment/summary_part.json",
        figure=report(
            "results/{area}/figures/fig15_tie_point_residuals.png",
            category="3.4 Block adjustment",
            caption="../report/fig15.rst",
        ),
    params:
        code=library_code("adjust_optical_rpc.py"),
        area=area_cfg,
        cfg=config["adjustment"],
    log:
        "logs/{area}/adjustment/adjust_optical_rpc.log",
    benchmark:
        "benchmarks/{area}/adjustment/adjust_optical_rpc.tsv"
    threads: 1
    priority: PRIORITY_UPSTREAM
    resources:
        # the LiDAR is streamed and only the points near the searched SAR rays are kept
        # (tie, check and candidate pixels), so the peak does not grow with the area:
        # measured 0.49 GB peak RSS on Munich and on a 4x LiDAR
        mem_mb=1000,
    script:
        "../scripts/adjust_optical_rpc.py"
