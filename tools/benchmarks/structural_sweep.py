"""Sweep of the structural descriptor's scales on one (synthetic) area (issue 15).

    python tools/benchmarks/structural_sweep.py [--area tiny] [--sigma 1 2 3]
        [--alpha 1 2 3] [--dog 0.7 1 1.5] [--grid axes|full] [--base 2 2 1] [--json out.json]

For each configuration of (``matching.structural_sigma_px``,
``structural_roewa_alpha_px``, ``structural_dog_sigma_px``) runs the workflow for the
area with ``matching.costs: [structural, structural_census]`` (``snakemake --cores 2``,
config/config.yaml plus a temporary configfile; the results of the area are overwritten,
one configuration after another) and collects Table 6's figures of each cost (points and
the median distance to the LiDAR planes of the original cloud, ``evaluation/{cost}/
accuracy.json``; the matched share and median absolute height error against the truth DSM,
``matching/{cost}/summary_part.json``), plus the window matchability
(:func:`saropt.matchability.window_matchability`, the protocol of docs/realism.md) of the
area's SAR image against its optical image resampled into the SAR geometry through the
truth DSM (``scene/truth_optical_in_sar.tif``: a co-registered pair).

``--grid axes`` (default): the centre (``--base``, default the shipped scales), then each
scale varied alone over its values with the other two at the centre's; ``--grid full``:
every combination.

Meant for an area the reported figures do not use (tiny): choosing the scales on the
reported data would tune toward the result.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
COSTS = ("structural", "structural_census")
#: the shipped scales (config/config.yaml): sigma, ROEWA alpha, DoG sigma [px]
KEYS = ("structural_sigma_px", "structural_roewa_alpha_px", "structural_dog_sigma_px")


def defaults() -> tuple[float, float, float]:
    m = yaml.safe_load((REPO / "config" / "config.yaml").read_text())["matching"]
    return tuple(float(m[k]) for k in KEYS)  # type: ignore[return-value]


def configurations(sigmas, alphas, dogs, grid: str, base=None):
    base = defaults() if base is None else tuple(float(v) for v in base)
    if grid == "full":
        return list(itertools.product(sigmas, alphas, dogs))
    out = [base]
    for axis, values in enumerate((sigmas, alphas, dogs)):
        for v in values:
            c = list(base)
            c[axis] = float(v)
            if tuple(c) not in out:
                out.append(tuple(c))
    return out


def run_workflow(area: str, conf, log: Path) -> float:
    res = f"results/{area}"
    targets = [f"{res}/evaluation/{c}/accuracy.json" for c in COSTS] + \
        [f"{res}/matching/{c}/summary_part.json" for c in COSTS] + \
        [f"{res}/scene/truth_optical_in_sar.tif"]
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump({"matching": {"costs": list(COSTS), **dict(zip(KEYS, conf))}}, f)
    cmd = [sys.executable, "-m", "snakemake", "--cores", "2", *targets, "--configfile",
           str(REPO / "config" / "config.yaml"), f.name, "--config", f"areas=[{area}]"]
    t0 = time.perf_counter()
    with open(log, "a") as fh:
        p = subprocess.run(cmd, cwd=REPO, stdout=fh, stderr=subprocess.STDOUT, check=False)
    Path(f.name).unlink()
    if p.returncode != 0:
        raise SystemExit(f"snakemake failed for {conf}: see {log}")
    return time.perf_counter() - t0


def collect(area: str, conf) -> dict:
    from saropt.io.raster import read_raster
    from saropt.matchability import window_matchability
    from saropt.matching.structural import StructuralParams

    res = REPO / "results" / area
    row: dict = dict(zip(KEYS, conf))
    for c in COSTS:
        acc = json.loads((res / "evaluation" / c / "accuracy.json").read_text())
        mat = json.loads((res / "matching" / c / "summary_part.json").read_text())["matching"][c]
        row[c] = {"points": acc["points"], "q50": acc["original"]["q50"],
                  "filtered_q50": acc["filtered"]["q50"],
                  "matched_share": mat["valid_fraction"],
                  "median_abs_height_error_m": mat["median_abs_height_error_m"]}
    sar, _ = read_raster(res / "preprocess" / "sar.tif")
    opt, _ = read_raster(res / "scene" / "truth_optical_in_sar.tif")
    sar, opt = np.asarray(sar, np.float64), np.asarray(opt, np.float64)
    mask = np.isfinite(sar) & np.isfinite(opt) & (sar > 0)
    sp = StructuralParams(spatial_sigma_px=conf[0], roewa_alpha_px=conf[1], dog_sigma_px=conf[2])
    m = window_matchability(sar, opt, mask, structural=sp)
    row["matchability"] = {"census": m.census, "mi": m.mi, "structural": m.structural,
                           "windows": m.windows}
    return row


def print_table(rows) -> None:
    print(f"{'sigma':>6}{'alpha':>6}{'dog':>6} | " + " | ".join(
        f"{c:>17}: pts    q50  share  |dh|" for c in COSTS) + " | window struct")
    for r in rows:
        cells = " | ".join(f"{r[c]['points']:>24d} {r[c]['q50']:6.2f} {r[c]['matched_share']:6.3f}"
                           f" {r[c]['median_abs_height_error_m']:5.2f}" for c in COSTS)
        print(f"{r[KEYS[0]]:6.2f}{r[KEYS[1]]:6.2f}{r[KEYS[2]]:6.2f} | {cells} | "
              f"{r['matchability']['structural']:6.3f} ({r['matchability']['windows']} windows)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--area", default="tiny")
    ap.add_argument("--sigma", nargs="+", type=float, default=[1.0, 1.5, 2.0, 3.0])
    ap.add_argument("--alpha", nargs="+", type=float, default=[1.0, 2.0, 3.0])
    ap.add_argument("--dog", nargs="+", type=float, default=[0.7, 1.0, 1.5])
    ap.add_argument("--grid", choices=("axes", "full"), default="axes")
    ap.add_argument("--base", nargs=3, type=float, default=None, metavar=("SIGMA", "ALPHA", "DOG"),
                    help="centre of the axes grid (default: config/config.yaml's scales)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--log", type=Path, default=Path("structural_sweep.log"))
    a = ap.parse_args(argv)
    rows = []
    for conf in configurations(a.sigma, a.alpha, a.dog, a.grid, a.base):
        wall = run_workflow(a.area, conf, a.log)
        rows.append({**collect(a.area, conf), "workflow_s": round(wall, 1)})
        print(json.dumps(rows[-1]), flush=True)
        if a.json is not None:
            a.json.write_text(json.dumps(rows, indent=1))
    print_table(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
