# Paper 2.1, 3.2 (Table 2): terrain-independent RPCs fitted to the SAR range-Doppler model.


rule fit_sar_rpc:
    input:
        annotation="results/{area}/preprocess/sar.xml",
        sar="results/{area}/preprocess/sar.tif",
    output:
        rpc_json="results/{area}/sar_rpc/sar.rpc.json",
        rpb="results/{area}/sar_rpc/sar.RPB",
        # the preprocessed SAR amplitude with the fitted RPC (gdalwarp -rpc, QGIS)
        vrt="results/{area}/sar_rpc/sar.vrt",
        table2=report(
            "results/{area}/sar_rpc/table2_rpc_fit.csv",
            category="3.2 SAR RPCs",
            caption="../report/table2.rst",
        ),
        summary="results/{area}/sar_rpc/summary_part.json",
    params:
        code=library_code("fit_sar_rpc.py"),
        area=area_cfg,
        cfg=config["sar_rpc"],
    log:
        "logs/{area}/sar_rpc/fit_sar_rpc.log",
    benchmark:
        "benchmarks/{area}/sar_rpc/fit_sar_rpc.tsv"
    threads: 1
    priority: PRIORITY_UPSTREAM
    resources:
        mem_mb=1000,
    script:
        "../scripts/fit_sar_rpc.py"
