"""Matching time and peak memory of each cost on one tile of a study area (issue 15).

    python tools/benchmarks/structural_speed.py RESULTS_DIR [--area munich] [--tile 1024]
        [--repeat 3] [--costs census structural structural_census]
        [--matching structural_sigma_px=2.0 ...]

Reads the area's preprocessed SAR / optical images, the fitted SAR RPC and the adjusted
optical RPC from ``RESULTS_DIR/{area}`` (a finished ``snakemake`` run), cuts the central
``tile`` x ``tile`` px of the SAR image (the optical image whole), and runs
:func:`saropt.matching.epipolar_volume.match_epipolar` with the workflow's matching config
(SRTM search centre) for each cost, each in a fresh process (peak RSS by
``resource.getrusage``), ``repeat`` times; prints the median wall time and CPU time (all threads; steadier than
the wall time on a shared machine), their ratios to census's and the peak RSS.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

CHILD = r"""
import json, resource, sys, time
import numpy as np
args = json.loads(sys.argv[1])
from saropt.config import load_yaml, validate_config
from saropt.io.dem import read_dem
from saropt.io.raster import read_raster
from saropt.io.rpc_readers import read_rpc
from saropt.matching.epipolar_volume import match_epipolar, params_from_config
from saropt.matching.files import read_image, search_centre
from saropt.tiling.layout import crop_rpc
res = args["res"]
raw = load_yaml(args["config"])
raw["matching"] = {**raw.get("matching", {}), **args.get("matching", {})}
cfg = validate_config(raw, args["schema"])["matching"]
sar, sv = read_image(f"{res}/preprocess/sar.tif")
opt, ov = read_image(f"{res}/preprocess/optical.tif")
rpc = read_rpc(f"{res}/sar_rpc/sar.rpc.json")
orpc = read_rpc(f"{res}/adjustment/optical_adjusted.rpc.json")
t = args["tile"]
r0, c0 = max((sar.shape[0] - t) // 2, 0), max((sar.shape[1] - t) // 2, 0)
win = (r0, min(r0 + t, sar.shape[0]), c0, min(c0 + t, sar.shape[1]))
sar, sv = sar[win[0]:win[1], win[2]:win[3]], sv[win[0]:win[1], win[2]:win[3]]
rpc = crop_rpc(rpc, win)
dem = read_dem(args["srtm"]) if args.get("srtm") else None
base, _ = search_centre(rpc, sar.shape, dem, args["mean_h"], cfg["height_source"] if dem else "mean")
params = params_from_config(cfg, args["cost"])
match_epipolar(sar[:64, :64], opt, rpc, orpc, base_height=np.asarray(base)[:64, :64] if np.ndim(base) else base,
               halfrange_m=float(cfg["height_halfrange_m"]), params=params, ref_valid=sv[:64, :64],
               other_valid=ov)  # compile
times, cpu = [], []
for _ in range(args["repeat"]):
    t0, c0 = time.perf_counter(), time.process_time()
    m = match_epipolar(sar, opt, rpc, orpc, base_height=base, halfrange_m=float(cfg["height_halfrange_m"]),
                       params=params, ref_valid=sv, other_valid=ov)
    times.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
print(json.dumps({"times": times, "cpu": cpu, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "valid": float(m.valid.mean()), "shape": list(sar.shape), "hypotheses": m.n_hyp}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--area", default="munich")
    ap.add_argument("--tile", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--costs", nargs="+", default=["census", "structural", "structural_census"])
    ap.add_argument("--matching", nargs="+", default=[], metavar="KEY=VALUE",
                    help="matching keys over config/config.yaml's (YAML values), e.g. "
                         "structural_sigma_px=2.0")
    a = ap.parse_args(argv)
    res = a.results / a.area
    if not (res / "preprocess" / "sar.tif").is_file():
        print(f"no finished run under {res}: run snakemake first", file=sys.stderr)
        return 2
    truth = json.loads((res / "scene" / "truth.json").read_text()) if (res / "scene" / "truth.json").is_file() else {}
    import yaml

    overrides = {k: yaml.safe_load(v) for k, v in (kv.split("=", 1) for kv in a.matching)}
    out = {}
    for cost in a.costs:
        args = {"res": str(res), "tile": a.tile, "repeat": a.repeat, "cost": cost,
                "config": str(REPO / "config" / "config.yaml"),
                "schema": str(REPO / "workflow" / "schemas" / "config.schema.yaml"),
                "srtm": str(res / "scene" / "srtm.tif") if (res / "scene" / "srtm.tif").is_file() else None,
                "mean_h": truth.get("mean_height_m"), "matching": overrides}
        p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], capture_output=True,
                           text=True, check=False)
        if p.returncode != 0:
            print(p.stderr[-3000:], file=sys.stderr)
            return 1
        out[cost] = json.loads(p.stdout.strip().splitlines()[-1])
    base = statistics.median(out["census"]["times"]) if "census" in out else None
    cbase = statistics.median(out["census"]["cpu"]) if "census" in out else None
    print(f"{'cost':<20}{'median s':>10}{'x census':>10}{'cpu s':>10}{'x census':>10}"
          f"{'peak MB':>10}{'valid':>8}")
    for cost, r in out.items():
        med, cmed = statistics.median(r["times"]), statistics.median(r["cpu"])
        ratio = f"{med / base:.2f}" if base else "-"
        cratio = f"{cmed / cbase:.2f}" if cbase else "-"
        print(f"{cost:<20}{med:>10.2f}{ratio:>10}{cmed:>10.2f}{cratio:>10}"
              f"{r['peak_mb']:>10.0f}{r['valid']:>8.3f}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
