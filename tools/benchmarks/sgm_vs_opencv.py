"""Speed of saropt's SGM against OpenCV StereoSGBM (MODE_HH, 8 paths), one process.

    python tools/benchmarks/sgm_vs_opencv.py [--rows 1000 --cols 1500 --ndisp 64 --repeat 5]

Both match the same synthetic rectified pair (seeded texture, a slanted plane plus boxes).
Prints the median and the minimum wall time of each over ``--repeat`` interleaved runs
(after one warm-up run that also compiles the numba kernels), their ratios, and the peak resident memory of a fresh
process matching rows x cols with ``--mem-ndisp`` disparities (128 by default).
Ours: census 5 x 5, 8 paths (then 16), left-right check, subpixel, volumes kept in a
`Workspace` between calls (and once more with fresh volumes per call). OpenCV: blockSize 5,
P1 = 8 * 25, P2 = 32 * 25, disp12MaxDiff 1 (its LR check), uniquenessRatio 0, no speckle
filter. Threads: numba uses NUMBA_NUM_THREADS (all cores by default; the SGM scans use
two); OpenCV's MODE_HH runs one thread whatever cv2.setNumThreads says. The 1-minute load
average is printed before and after: on a shared machine other jobs slow both matchers,
and the two-thread scans more than OpenCV's single thread; the CPU seconds (all threads
summed, time.process_time) are printed too, as the load-independent cost of each run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter

#: this script's folder (the child process imports make_pair from it)
HERE = Path(__file__).resolve().parent



#: the matcher's settings of the published comparison (one level, census 5 x 5, the
#: Middlebury penalties): the workflow's SAR-optical defaults are not a rectified-stereo
#: benchmark
RECTIFIED = {"levels": 1, "census_window": (5, 5), "p1": 0.35, "p2": 1.4, "seed": 0}

def make_pair(rows: int, cols: int, ndisp: int, seed: int = 0):
    """uint8 left/right pair with left(r, x) = right(r, x - d); d up to ndisp - 4."""
    rng = np.random.default_rng(seed)
    margin = ndisp + 8
    base = gaussian_filter(rng.random((rows, cols + margin)), 1.0)
    base = np.rint(255 * (base - base.min()) / np.ptp(base)).astype(np.uint8)
    yy, xx = np.mgrid[0:rows, 0:cols]
    disp = 4 + (ndisp - 12) * (xx / cols * 0.6 + yy / rows * 0.3)
    disp[(yy // 150) % 2 == (xx // 200) % 2] += 4
    disp = np.rint(disp).astype(np.int64)
    right = base[:, margin:margin + cols]
    left = base[np.arange(rows)[:, None], margin + xx - disp]
    return left, right, disp


def peak_memory_child(rows: int, cols: int, ndisp: int, paths: int) -> float:
    code = (
        f"import resource, numpy as np, sys; sys.path.insert(0, {str(HERE)!r});"
        "from sgm_vs_opencv import make_pair; from saropt.matching import match_rectified;"
        f"l, r, _ = make_pair({rows}, {cols}, {ndisp});"
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss;"
        f"match_rectified(l, r, 0, {ndisp - 1}, paths={paths}, **{RECTIFIED!r});"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, base)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout.split()
    return int(out[0]) / 1024.0   # ru_maxrss is in KiB on Linux


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1000)
    ap.add_argument("--cols", type=int, default=1500)
    ap.add_argument("--ndisp", type=int, default=64)
    ap.add_argument("--mem-ndisp", type=int, default=128)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-memory", action="store_true")
    args = ap.parse_args(argv)
    from saropt.matching import match_rectified

    left, right, truth = make_pair(args.rows, args.cols, args.ndisp)
    nd = args.ndisp
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=nd, blockSize=5, P1=8 * 25,
                                 P2=32 * 25, disp12MaxDiff=1, uniquenessRatio=0,
                                 speckleWindowSize=0, mode=cv2.STEREO_SGBM_MODE_HH)
    import os

    res = {"rows": args.rows, "cols": args.cols, "ndisp": nd,
           "load_avg_1min_before": os.getloadavg()[0]}
    from saropt.matching.sgm import Workspace

    # both keep their buffers between calls: OpenCV in its StereoSGBM object, ours in a
    # Workspace (without it every call pays the page faults of two fresh volumes)
    runs = {"opencv_hh": lambda: sgbm.compute(left, right)}
    spaces = {8: Workspace(), 16: Workspace()}
    for paths in (8, 16):
        runs[f"ours_census_{paths}"] = (
            lambda paths=paths: match_rectified(left, right, 0, nd - 1, paths=paths,
                                                workspace=spaces[paths], **RECTIFIED))
    runs["ours_census_8_fresh_volumes"] = lambda: match_rectified(left, right, 0, nd - 1, paths=8,
                                                                  **RECTIFIED)
    times = {k: [] for k in runs}
    cpu = {k: [] for k in runs}
    for k, fn in runs.items():
        fn()                                 # warm-up (numba compilation)
    for _ in range(args.repeat):             # interleaved, so load changes hit all alike
        for k, fn in runs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            times[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    for k, t in times.items():
        res[f"{k}_median_s"] = statistics.median(t)
        res[f"{k}_min_s"] = min(t)
        # CPU seconds of all threads: what the run costs whatever else loads the machine
        res[f"{k}_cpu_median_s"] = statistics.median(cpu[k])
    for stat in ("median", "min"):
        cv = res[f"opencv_hh_{stat}_s"]
        res[f"ratio_8_paths_{stat}"] = res[f"ours_census_8_{stat}_s"] / cv
        res[f"ratio_16_paths_{stat}"] = res[f"ours_census_16_{stat}_s"] / cv
    res["cpu_ratio_8_paths"] = res["ours_census_8_cpu_median_s"] / res["opencv_hh_cpu_median_s"]
    res["cpu_ratio_16_paths"] = res["ours_census_16_cpu_median_s"] / res["opencv_hh_cpu_median_s"]
    d_ours = match_rectified(left, right, 0, nd - 1, paths=8, **RECTIFIED)
    d_cv = sgbm.compute(left, right).astype(np.float32) / 16.0
    d_cv[d_cv < 0] = np.nan
    for name, d in (("ours", d_ours), ("opencv", d_cv)):
        ok = np.isfinite(d)
        res[f"{name}_valid"] = float(ok.mean())
        res[f"{name}_bad1"] = float((np.where(ok, np.abs(d - truth), np.inf) > 1).mean())
    res["load_avg_1min_after"] = os.getloadavg()[0]
    if not args.no_memory:
        res[f"peak_rss_mib_{args.mem_ndisp}_disp_16_paths"] = peak_memory_child(
            args.rows, args.cols, args.mem_ndisp, 16)
    for k, v in res.items():
        print(f"{k:32s} {v:.3f}" if isinstance(v, float) else f"{k:32s} {v}")
    return res


if __name__ == "__main__":
    json.dumps(main())
