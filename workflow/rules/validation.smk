# Real-data validation (target `validation`): SAR RPCs fitted to real orbits (Sentinel-1
# StripMap, ICEYE GRD, copies in resources/validation) and RPC stereo on the real Pleiades
# pair of ../shared/data/stereo/s2p (read in place when present, never copied).

SAR_VALIDATION_CASES = ["s1_stripmap", "iceye_grd"]


rule validate_sar_rpc:
    output:
        rpcs=expand("results/validation/{case}/sar.rpc.json", case=SAR_VALIDATION_CASES),
        table="results/validation/sar_rpc_real_orbits.csv",
    params:
        cases=SAR_VALIDATION_CASES,
        # relative to the working directory (the repository): no machine path in a param
        resource_dir="resources/validation",
        cfg=config["sar_rpc"],
    log:
        "logs/validation/validate_sar_rpc.log",
    threads: 1
    resources:
        mem_mb=1500,
    script:
        "../scripts/validate_sar_rpc.py"


rule validate_s2p_pair:
    output:
        comparison="results/validation/s2p_pair/comparison.json",
    params:
        data_dir=config["validation"]["s2p_pair_dir"],
        cfg=config["validation"],
        matching=config["matching"],
    log:
        "logs/validation/validate_s2p_pair.log",
    benchmark:
        "benchmarks/validation/validate_s2p_pair.tsv"
    threads: 2
    resources:
        # measured peak 0.5 GB (700 x 700 ROI, 71 height steps); 3x for headroom
        mem_mb=1500,
    script:
        "../scripts/validate_s2p_pair.py"


rule validation:
    input:
        rules.validate_sar_rpc.output,
        rules.validate_s2p_pair.output,
