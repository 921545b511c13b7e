# Paper 2.2, 3.3 (Figs 9-14, 16): SAR-optical epipolar curves before and after adjustment.


rule analyse_epipolar:
    input:
        sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
        optical="results/{area}/preprocess/optical.tif",
        optical_adjusted_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
        # the SAR image (Figs 9, 12) and its rigorous model (Eq. 32 fitted on it)
        sar="results/{area}/preprocess/sar.tif",
        sar_annotation="results/{area}/preprocess/sar.xml",
    output:
        table=report(
            "results/{area}/epipolar/epipolar_analysis.csv",
            category="3.3 Epipolar curves",
            caption="../report/epipolar.rst",
        ),
        summary="results/{area}/epipolar/summary_part.json",
        figures=report(
            directory("results/{area}/figures/epipolar"),
            patterns=["{name}.png"],
            category="3.3 Epipolar curves",
            caption="../report/epipolar.rst",
        ),
    params:
        code=library_code("analyse_epipolar.py"),
        area=area_cfg,
        cfg=config["epipolar"],
    log:
        "logs/{area}/epipolar/analyse_epipolar.log",
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/analyse_epipolar.py"
