"""Scale check (issue 8): a study area 4 times larger against the default one, in one run.

Writes two area files into the work folder, the default area as it is and a copy whose
study sub-scene is twice as long on each side (e.g. 1000 x 1500 -> 2000 x 3000 px), runs the
workflow for each from scratch, one after the other on the same machine, and reports

* the wall-clock time of each run and their ratio (target: <= 4.5),
* per rule, the summed job time and the largest peak memory (max_rss of Snakemake's
  benchmark files, i.e. the resident set of the job's process tree), for both areas, so
  that per-job memory can be compared (the per-tile jobs should not grow with the area).

    python tools/benchmarks/scale_4x.py --workdir /tmp/scale --cores 2 --costs census
    python tools/benchmarks/scale_4x.py --base tiny --workdir /tmp/scale_tiny   # a quick try

Every snakemake call runs under `timeout -k 30` (snakemake traps SIGTERM). The report is
printed and written to WORKDIR/scale_4x.json.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]


def area_files(base: str, factor: int, out: Path) -> tuple[str, str]:
    """Copy ``base`` and write ``{base}_{factor**2}x`` with study rows/cols times ``factor``."""
    out.mkdir(parents=True, exist_ok=True)
    src = yaml.safe_load((REPO / "config" / "areas" / f"{base}.yaml").read_text())
    (out / f"{base}.yaml").write_text(yaml.safe_dump(src, sort_keys=False))
    big = json.loads(json.dumps(src))
    big["study"]["rows"] = int(src["study"]["rows"]) * factor
    big["study"]["cols"] = int(src["study"]["cols"]) * factor
    ref = big.get("reference", {})
    for key in ("tie_points", "check_points"):  # same density of points per area
        if key in ref:
            ref[key] = int(ref[key]) * factor * factor
    name = f"{base}_{factor * factor}x"
    (out / f"{name}.yaml").write_text(yaml.safe_dump(big, sort_keys=False))
    return base, name


def run_area(workdir: Path, area_dir: Path, area: str, cores: int, costs, extra, timeout_s: int):
    cmd = ["timeout", "-k", "30", str(timeout_s), sys.executable, "-m", "snakemake",
           "--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir),
           "--configfile", str(REPO / "config" / "config.yaml"), "--cores", str(cores),
           "--config", f"areas=[{area}]", f"area_dir={area_dir}",
           f"matching={{'costs': [{', '.join(repr(c) for c in costs)}]}}", *extra,
           "--", f"results/{area}/summary.json"]  # fmt: skip
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    (workdir / f"snakemake_{area}.log").write_text(res.stdout + res.stderr)
    if res.returncode != 0:
        raise SystemExit(f"run of {area} failed (rc {res.returncode}); see {workdir / f'snakemake_{area}.log'}")
    return wall


def benchmark_table(workdir: Path, area: str) -> dict[str, dict]:
    """Per rule (benchmark file folder), job count, summed seconds and largest max_rss [MB]."""
    rules: dict[str, dict] = {}
    for tsv in sorted((workdir / "benchmarks" / area).rglob("*.tsv")):
        rel = tsv.relative_to(workdir / "benchmarks" / area)
        rule = "tiles/" + rel.parts[0] if "tiles" in rel.parts else "/".join(rel.parts[:1] + (tsv.stem,))
        with tsv.open() as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
        r = rules.setdefault(rule, {"jobs": 0, "seconds": 0.0, "max_rss_mb": 0.0})
        for row in rows:
            r["jobs"] += 1
            r["seconds"] += float(row["s"])
            rss = row.get("max_rss", "NA")
            if rss not in ("NA", "-", ""):
                r["max_rss_mb"] = max(r["max_rss_mb"], float(rss))
    return rules


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="munich", help="default study area (config/areas/BASE.yaml)")
    ap.add_argument("--factor", type=int, default=2, help="linear size factor (2 -> 4x the area)")
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--costs", nargs="+", default=["census", "mi", "mi_census"])
    ap.add_argument("--timeout-s", type=int, default=6 * 3600, help="per run")
    ap.add_argument("--extra", nargs=argparse.REMAINDER, default=[], help="more snakemake arguments")
    args = ap.parse_args(argv)
    args.workdir.mkdir(parents=True, exist_ok=True)
    area_dir = args.workdir / "areas"
    small, big = area_files(args.base, args.factor, area_dir)
    report = {"command": " ".join([sys.executable, *sys.argv]), "cores": args.cores, "costs": args.costs}
    for area in (small, big):
        wall = run_area(args.workdir / area, area_dir, area, args.cores, args.costs, args.extra, args.timeout_s)
        report[area] = {"wall_s": round(wall, 1), "rules": benchmark_table(args.workdir / area, area)}
        print(f"{area}: {wall:.1f} s", flush=True)
    report["time_ratio"] = round(report[big]["wall_s"] / report[small]["wall_s"], 3)
    print(json.dumps(report, indent=2))
    (args.workdir / "scale_4x.json").write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
