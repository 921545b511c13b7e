# Paper 3.5 (Fig 17): ground points from the SAR height map, point cloud (LAZ) and DSM.


# With tiling.enabled (config), workflow/rules/tiles.smk defines this rule as the merge of
# per-tile jobs instead, with the same outputs.
if not config["tiling"]["enabled"]:

    rule reconstruct:
        input:
            height="results/{area}/matching/{cost}/height.tif",
            valid="results/{area}/matching/{cost}/valid.tif",
            confidence="results/{area}/matching/{cost}/confidence.tif",
            sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
            optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
            # the points' LAS intensity: the SAR amplitude of their source pixels
            sar="results/{area}/preprocess/sar.tif",
        output:
            points="results/{area}/reconstruction/{cost}/points.laz",
            dsm="results/{area}/reconstruction/{cost}/dsm.tif",
            summary="results/{area}/reconstruction/{cost}/summary_part.json",
        params:
            code=library_code("reconstruct.py"),
            area=area_cfg,
            cfg=RECONSTRUCT_CFG,
        log:
            "logs/{area}/reconstruction/{cost}/reconstruct.log",
        benchmark:
            "benchmarks/{area}/reconstruction/{cost}/reconstruct.tsv"
        threads: 1
        priority: PRIORITY_RECONSTRUCTION
        resources:
            mem_mb=2000,
        script:
            "../scripts/reconstruct.py"
