"""Peak memory and time of the evaluate script, default-size inputs vs a 4x larger area (issue 8).

Builds a 4x input from an evaluated area's files by tiling them 2 x 2 (each copy shifted by
the reconstructed cloud's extent, so the copies do not overlap): the LiDAR LAZ (streamed,
raw coordinates shifted, never held whole), the reconstructed and the SRTM-filtered clouds,
and an SRTM-like DEM over the larger extent (the original DEM sampled at the shifted
positions). Then runs ``workflow/scripts/evaluate.py`` outside Snakemake under
``/usr/bin/time -v`` on both inputs and reports wall time and peak RSS; with ``--before REV``
also the script and library of that git revision, for a before/after comparison.

    python tools/benchmarks/evaluate_4x.py --inputs /tmp/ev8 --workdir /tmp/ev8/scale --before 4bf16e9

``--inputs`` holds points.laz, filtered.laz, lidar.laz and srtm.tif (e.g. copies of
results/munich/reconstruction/census/points.laz, results/munich/evaluation/census/filtered.laz,
results/munich/scene/lidar.laz and results/munich/scene/srtm.tif). The report is printed and
written to WORKDIR/evaluate_4x.json.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
#: tiles per side of the larger input (2: 4 times the area)
FACTOR = 2
#: LiDAR points per chunk while tiling
CHUNK = 2_000_000

RUNNER = r'''
import importlib.util, sys, time
from pathlib import Path
from types import SimpleNamespace
script, indir, outdir, block = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3]), sys.argv[4]
outdir.mkdir(parents=True, exist_ok=True)
cfg = {"knn": 6, "srtm_threshold_m": 5.0, "near_threshold_m": 1.0}
if block != "-":
    cfg["block_size_m"] = float(block)
smk = SimpleNamespace(
    input=SimpleNamespace(**{k: str(indir / f"{k}.{e}") for k, e in (
        ("points", "laz"), ("filtered", "laz"), ("lidar", "laz"), ("srtm", "tif"))}),
    output=SimpleNamespace(accuracy=str(outdir / "accuracy.json"),
                           distances=str(outdir / "distances.npz"),
                           summary=str(outdir / "summary_part.json")),
    params=SimpleNamespace(cfg=cfg, area={}), wildcards=SimpleNamespace(cost="census", area="x"),
    resources=SimpleNamespace(tmpdir=str(outdir)), log=[str(outdir / "evaluate.log")], threads=1)
sys.path.insert(0, str(Path(script).parent))
spec = importlib.util.spec_from_file_location("evaluate_script", script)
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
t0 = time.perf_counter()
mod.main(smk)
print(f"main_s {time.perf_counter() - t0:.2f}")
'''


def tile_inputs(src: Path, dst: Path) -> dict:
    """Write the FACTOR x FACTOR tiled copy of the four inputs into ``dst``."""
    import laspy

    from saropt.geodesy import transform_xy
    from saropt.io.dem import ELLIPSOID, read_dem, sample_dem, write_dem
    from saropt.io.las import extra_dimensions, read_points, write_points

    dst.mkdir(parents=True, exist_ok=True)
    xyz, crs, _ = read_points(src / "points.laz")
    span = np.ceil((xyz[:, :2].max(axis=0) - xyz[:, :2].min(axis=0)) / 10.0) * 10.0 + 10.0
    shifts = [(i * span[0], j * span[1]) for i in range(FACTOR) for j in range(FACTOR)]
    for name in ("points", "filtered"):
        a, acrs, ex = read_points(src / f"{name}.laz")
        ex = extra_dimensions(ex)
        big = np.concatenate([a + [dx, dy, 0.0] for dx, dy in shifts])
        write_points(dst / f"{name}.laz", big, crs=acrs,
                     extra={k: np.concatenate([v] * len(shifts)) for k, v in ex.items()})
    with laspy.open(src / "lidar.laz") as reader:
        header = reader.header
        scale = header.scales
        lidar_points = header.point_count * len(shifts)
        with laspy.open(dst / "lidar.laz", mode="w", header=header) as writer:
            for dx, dy in shifts:
                for rec in reader.chunk_iterator(CHUNK):
                    rec.X = rec.X + round(dx / scale[0])
                    rec.Y = rec.Y + round(dy / scale[1])
                    writer.write_points(rec)
                reader.seek(0)
    dem = read_dem(src / "srtm.tif")
    tr = dem.transform
    lo = xyz[:, :2].min(axis=0) - 100.0
    hi = xyz[:, :2].max(axis=0) + np.array(shifts[-1]) + 100.0
    lon, lat = transform_xy(np.array([lo[0], hi[0], lo[0], hi[0]]),
                            np.array([lo[1], lo[1], hi[1], hi[1]]), crs, 4326)
    cols = int(np.ceil((lon.max() - tr.c) / tr.a)) + 2
    rows = int(np.ceil((lat.min() - tr.f) / tr.e)) + 2
    cc, rr = np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5)
    plon, plat = tr.c + cc * tr.a, tr.f + rr * tr.e
    e, n = transform_xy(plon, plat, 4326, crs)
    z = np.full(e.shape, np.nan)
    for dx, dy in shifts:  # each post from the tile it lies in (the first one that has it)
        olon, olat = transform_xy(e - dx, n - dy, crs, 4326)
        z = np.where(np.isnan(z), sample_dem(dem, olon, olat), z)
    z = np.where(np.isnan(z), np.nanmean(z), z)
    write_dem(dst / "srtm.tif", z, tr, vertical_datum=ELLIPSOID)
    return {"shift_m": [float(s) for s in span], "points": int(len(xyz) * len(shifts)),
            "lidar_points": int(lidar_points)}


def before_script(rev: str, dst: Path) -> Path:
    """The evaluate script and library of git revision ``rev``, importable side by side."""
    dst.mkdir(parents=True, exist_ok=True)
    lib = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:src/saropt/evaluation/api.py"],
                         check=True, capture_output=True, text=True).stdout
    script = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:workflow/scripts/evaluate.py"],
                            check=True, capture_output=True, text=True).stdout
    (dst / "evaluate_lib_before.py").write_text(lib)
    script = script.replace("from saropt.evaluation.api import", "from evaluate_lib_before import")
    (dst / "evaluate_before.py").write_text(script)
    return dst / "evaluate_before.py"


def run(script: Path, indir: Path, outdir: Path, block: str) -> dict:
    cmd = ["/usr/bin/time", "-v", sys.executable, "-c", RUNNER, str(script), str(indir),
           str(outdir), block]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"{script} on {indir} failed:\n{res.stderr[-3000:]}")
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", res.stderr).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", res.stderr)
    parts = [float(p) for p in wall.group(1).split(":")]
    wall_s = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
    main_s = float(re.search(r"main_s ([\d.]+)", res.stdout).group(1))
    acc = json.loads((outdir / "accuracy.json").read_text())
    return {"script": str(script), "inputs": str(indir), "max_rss_mb": rss_kb / 1024.0,
            "wall_s": wall_s, "main_s": main_s, "points": acc["points"],
            "lidar_points": acc["lidar_points"], "median_m": acc["original"]["q50"],
            "blocks": acc.get("blocks")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--inputs", type=Path, required=True)
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--before", help="git revision whose evaluate script to run as well")
    ap.add_argument("--block-size-m", default="-", help="evaluation block size [m] ('-': default)")
    ap.add_argument("--sizes", default="1,4", help="which inputs: 1 (default), 4 (tiled), or both")
    args = ap.parse_args()
    big = args.workdir / "inputs_4x"
    report: dict = {"runs": []}
    sizes = args.sizes.split(",")
    if "4" in sizes and not (big / "srtm.tif").exists():
        report["tiling"] = tile_inputs(args.inputs, big)
    scripts = {"after": REPO / "workflow" / "scripts" / "evaluate.py"}
    if args.before:
        scripts["before"] = before_script(args.before, args.workdir / "before")
    for label, script in scripts.items():
        for size in sizes:
            indir = args.inputs if size == "1" else big
            r = run(script, indir, args.workdir / f"out_{label}_{size}x", args.block_size_m)
            r.update(version=label, size=f"{size}x")
            report["runs"].append(r)
            print(f"{label:6s} {size}x: {r['max_rss_mb']:7.0f} MB peak RSS, {r['wall_s']:6.1f} s wall "
                  f"({r['lidar_points']} LiDAR, {r['points']} points)", flush=True)
    (args.workdir / "evaluate_4x.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
