# Paper 2.4, 3.5: semi-global matching along SAR-optical epipolar curves, per cost function.


# With tiling.enabled (config), workflow/rules/tiles.smk defines this rule as the merge of
# per-tile jobs instead, with the same outputs.
if not config["tiling"]["enabled"]:

    rule match:
        input:
            unpack(truth_inputs),
            sar="results/{area}/preprocess/sar.tif",
            optical="results/{area}/preprocess/optical.tif",
            sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
            optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
            srtm=raw_product("srtm"),
        output:
            height="results/{area}/matching/{cost}/height.tif",
            disparity="results/{area}/matching/{cost}/disparity.tif",
            valid="results/{area}/matching/{cost}/valid.tif",
            confidence="results/{area}/matching/{cost}/confidence.tif",
            summary="results/{area}/matching/{cost}/summary_part.json",
        params:
            code=library_code("match.py"),
            area=area_cfg,
            cfg=config["matching"],
        log:
            "logs/{area}/matching/{cost}/match.log",
        benchmark:
            "benchmarks/{area}/matching/{cost}/match.tsv"
        threads: AREA_THREADS
        priority: PRIORITY_MATCHING
        resources:
            mem_mb=2500,
        script:
            "../scripts/match.py"
