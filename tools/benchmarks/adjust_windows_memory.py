"""Peak memory of the adjust rule's image part (issue 8): automatic tie-point candidates and
census matching from whole images (``read_raster``) against window readers.

Each run is a fresh process (peak resident set from ``getrusage``) on an area's
``results/{area}`` folder of a finished run: 200 Shi-Tomasi candidates, heights where their
SAR rays meet the SRTM (no LiDAR: the LiDAR reads are bounded by the candidates, not the
images), census similarity. Both modes must give the same tie points bit for bit.

    python tools/benchmarks/adjust_windows_memory.py /tmp/scale/munich/results/munich \\
        /tmp/scale/munich_4x/results/munich_4x
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
import numpy as np
from saropt.io.dem import read_dem, sample_dem
from saropt.io.raster import read_raster
from saropt.io.raster_windows import WindowReader, raster_info
from saropt.sensors.rpc import RPCModel
from saropt.adjustment.tiepoints.match import find_tie_points, height_hypotheses, tie_point_candidates
from saropt.io.rpc_readers import read_rpc

res, mode, out = sys.argv[1:4]
sar = read_rpc(f"{res}/sar_rpc/sar.rpc.json")
dem = read_dem(f"{res}/scene/srtm.tif")
z = dem.heights[np.isfinite(dem.heights)]
h_range = (float(z.min()) - 5.0, float(z.max()) + 5.0)
surf = lambda lon, lat: sample_dem(dem, lon, lat)
t0 = time.process_time()


def match(s_img, o_img, opt):
    cand = tie_point_candidates(s_img, 200)
    hyps = height_hypotheses(sar, *cand, surf, h_range)
    return find_tie_points(s_img, o_img, sar, opt, n_candidates=200, h_range=h_range,
                           surface=surf, similarity="census", candidates=cand,
                           hypotheses=hyps, min_score=0.2)


if mode == "whole":
    s_img, _ = read_raster(f"{res}/preprocess/sar.tif")
    o_img, o_meta = read_raster(f"{res}/preprocess/optical.tif")
    tp = match(s_img, o_img, o_meta["rpc"])
else:
    o_meta = raster_info(f"{res}/preprocess/optical.tif")
    with WindowReader(f"{res}/preprocess/sar.tif") as s_img, \
            WindowReader(f"{res}/preprocess/optical.tif") as o_img:
        tp = match(s_img, o_img, o_meta["rpc"])
np.save(out, np.column_stack([tp.sar_row, tp.sar_col, tp.opt_row, tp.opt_col, tp.height_m,
                              tp.score]))
print(json.dumps({"matched": len(tp), "cpu_s": round(time.process_time() - t0, 1),
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024}))
"""


def main(results_dirs: list[str]) -> None:
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        for res in results_dirs:
            got = {}
            for mode in ("whole", "windows"):
                out = Path(tmp) / f"{mode}.npy"
                p = subprocess.run([sys.executable, "-c", CHILD, res, mode, str(out)],
                                   capture_output=True, text=True, check=True)
                got[mode] = (json.loads(p.stdout.strip().splitlines()[-1]), np.load(out))
                print(f"{Path(res).name:12s} {mode:8s} {got[mode][0]}", flush=True)
            same = np.array_equal(got["whole"][1], got["windows"][1])
            print(f"{Path(res).name:12s} tie points identical: {same}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
