# Real-data validation (target `validation`): SAR RPCs fitted to real orbits (Sentinel-1
# StripMap, ICEYE GRD, copies in resources/validation) and RPC stereo on the real Pleiades
# pair and triplet of ../shared/data/stereo/s2p (read in place when present, never copied).

import re

from saropt.stereo.case_files import case_present, discover_cases

SAR_VALIDATION_CASES = ["s1_stripmap", "iceye_grd"]


rule validate_sar_rpc:
    output:
        rpcs=expand("results/validation/{case}/sar.rpc.json", case=SAR_VALIDATION_CASES),
        rpbs=expand("results/validation/{case}/sar.RPB", case=SAR_VALIDATION_CASES),
        table="results/validation/sar_rpc_real_orbits.csv",
    params:
        code=library_code("validate_sar_rpc.py"),
        cases=SAR_VALIDATION_CASES,
        resource_dir=repo_file("resources/validation"),
        cfg=config["sar_rpc"],
    log:
        "logs/validation/validate_sar_rpc.log",
    threads: 1
    resources:
        mem_mb=1500,
    script:
        "../scripts/validate_sar_rpc.py"


# s2p's cases (scenes with s2p's own DSM): those named in config and any other the folder
# holds; a case that is absent is reported as such (s2p_case_absent), never an error.
S2P_DIR = config["validation"]["s2p_pair_dir"]
S2P_CASES = sorted(set(config["validation"]["s2p_cases"]) | set(discover_cases(S2P_DIR)))
S2P_PRESENT = [c for c in S2P_CASES if case_present(S2P_DIR, c)]
S2P_ABSENT = [c for c in S2P_CASES if c not in S2P_PRESENT]


def s2p_case_pattern(cases):
    """A wildcard regex matching exactly these case names (none: matches nothing)."""
    return "|".join(re.escape(c) for c in cases) or "(?!x)x"


def s2p_case_outputs(case):
    """The files the validation target wants of a case: all of them when present."""
    out = [f"results/validation/s2p_{case}/comparison.json"]
    if case in S2P_PRESENT:
        out += [f"results/validation/s2p_{case}/dsm.tif",
                f"results/validation/s2p_{case}/dsm_difference.png"]
    return out


rule validate_s2p_case:
    output:
        comparison="results/validation/s2p_{case}/comparison.json",
        dsm="results/validation/s2p_{case}/dsm.tif",
        pairs=directory("results/validation/s2p_{case}/pairs"),
        figure="results/validation/s2p_{case}/dsm_difference.png",
    wildcard_constraints:
        case=s2p_case_pattern(S2P_PRESENT),
    params:
        code=library_code("validate_s2p_case.py"),
        data_dir=S2P_DIR,
        cfg=config["validation"],
        matching=config["matching"],
    log:
        "logs/validation/validate_s2p_{case}.log",
    benchmark:
        "benchmarks/validation/validate_s2p_{case}.tsv"
    threads: 2
    resources:
        # measured peak RSS 0.45 GB on the pair (700 x 700 ROI, 71 height steps), 0.48 GB on
        # the triplet (two pairs and the three-view intersection); 3x for headroom
        mem_mb=1500,
    script:
        "../scripts/validate_s2p_case.py"


rule s2p_case_absent:
    output:
        comparison="results/validation/s2p_{case}/comparison.json",
    wildcard_constraints:
        case=s2p_case_pattern(S2P_ABSENT),
    params:
        code=library_code("validate_s2p_case.py"),
        data_dir=S2P_DIR,
    log:
        "logs/validation/validate_s2p_{case}.log",
    threads: 1
    resources:
        mem_mb=200,
    script:
        "../scripts/validate_s2p_case.py"


rule validation:
    input:
        rules.validate_sar_rpc.output,
        [f for case in S2P_CASES for f in s2p_case_outputs(case)],
