"""Cold and warm workflow runs from a fresh clone: where the time goes, per rule (issue 19).

    python tools/benchmarks/cold_start.py [--areas tiny] [--runs cold,warm] [--keep DIR]

Clones the repository's committed HEAD into a temporary folder (no ``__pycache__``, so no
numba cache: every kernel compiles), runs ``snakemake --cores 2`` there with that clone's
``src`` first on ``PYTHONPATH`` and its own ``NUMBA_CACHE_DIR``, then removes ``results``
and runs again (warm: the kernels load from the cache). Each rule process appends its
start-up, ``main`` and numba-compile seconds (:mod:`saropt.io.rule_profile`); the script
prints one table per run (per rule: jobs, summed process start-up, main, compile wall and
compile CPU seconds) and the wall time of each run, and with ``--kernels N`` the N kernels
with the most exclusive compile CPU seconds (summed over the jobs, per rule).
``--areas default`` runs the shipped default areas (config.yaml's).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


#: yardstick of the machine's speed, measured before and after each run: this shared
#: machine's speed varies by 2-3x within minutes (its neighbours' load: the same
#: fit_sar_rpc job took 0.8 and 3.1 CPU seconds in two runs of one hour), so a wall time is
#: quoted with it. What a rule job does most: start Python and import the heavy libraries
#: (numba, scipy.spatial, rasterio), then stream memory [repetitions]
CALIBRATION_REPEATS = 3


def calibration_s() -> float:
    """Median seconds of a fixed job-like workload: a fresh interpreter importing numba,
    scipy.spatial and rasterio, and a 200 MB numpy copy and sum."""
    import numpy as np

    times = []
    for _ in range(CALIBRATION_REPEATS):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import numba, scipy.spatial, rasterio"], check=True)
        a = np.ones(25_000_000)
        float((a * 2.0).sum())
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def run(clone: Path, areas: str, profile: Path) -> float:
    # the clone's own, empty numba cache: not the shared one of saropt.numba_cache
    env = dict(os.environ, PYTHONPATH=str(clone / "src"), NUMBA_CACHE_DIR=str(clone / ".numba_cache"),
               SAROPT_NUMBA_CACHE_DIR="", SAROPT_RULE_PROFILE=str(profile))
    cmd = [sys.executable, "-m", "snakemake", "--cores", "2", "--quiet"]
    if areas != "default":
        cmd += ["--config", f"areas=[{areas}]"]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=clone, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"snakemake failed ({res.returncode}):\n{res.stderr[-4000:]}")
    return wall


def table(profile: Path, wall: float, title: str) -> str:
    rows: dict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0, 0.0, 0.0])
    for r in records(profile):
        acc = rows[r["rule"]]
        acc[0] += 1
        acc[1] += r["startup_s"]
        acc[2] += r["main_s"]
        acc[3] += r["compile_s"]
        acc[4] += r.get("compile_cpu_s", float("nan"))
    out = [f"## {title}: {wall:.0f} s wall", "",
           "| rule | jobs | start-up [s] | main [s] | of which numba compile [s] | compile CPU [s] |",
           "|---|---:|---:|---:|---:|---:|"]
    tot = [0, 0.0, 0.0, 0.0, 0.0]
    for rule, acc in sorted(rows.items(), key=lambda kv: -kv[1][2]):
        n, st, mn, cp, cpu = acc
        out.append(f"| {rule} | {n:.0f} | {st:.1f} | {mn:.1f} | {cp:.1f} | {cpu:.1f} |")
        tot = [t + a for t, a in zip(tot, acc)]
    out.append(f"| **all** | {tot[0]:.0f} | {tot[1]:.1f} | {tot[2]:.1f} | {tot[3]:.1f} | {tot[4]:.1f} |")
    return "\n".join(out)


def records(profile: Path) -> list[dict]:
    return [json.loads(line) for line in profile.read_text().splitlines()]


def kernel_table(profile: Path, top: int) -> str:
    """The ``top`` kernels by exclusive compile CPU seconds, summed per rule over its jobs."""
    acc: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0, 0.0])
    for r in records(profile):
        for name, (n, cpu) in r.get("kernels", {}).items():
            a = acc[(r["rule"], name)]
            a[0] += n
            a[1] += cpu
    out = ["| rule | kernel | specialisations | exclusive compile CPU [s] |", "|---|---|---:|---:|"]
    for (rule, name), (n, cpu) in sorted(acc.items(), key=lambda kv: -kv[1][1])[:top]:
        out.append(f"| {rule} | `{name.removeprefix('saropt.')}` | {n:.0f} | {cpu:.1f} |")
    return "\n".join(out)


def timeline_table(profile: Path, wall: float) -> str:
    """How the jobs used the two cores: per rule the summed wall and CPU seconds of ``main``
    (CPU over wall: the cores a job kept busy), and the share of the run's wall time with
    0, 1 and 2 or more jobs in ``main`` at once."""
    recs = [r for r in records(profile) if "start_epoch" in r]
    if not recs:
        return "(no start times in the profile: an older rule_profile)"
    acc: dict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0])
    for r in recs:
        a = acc[r["rule"]]
        a[0] += 1
        a[1] += r["main_s"]
        a[2] += r.get("main_cpu_s", float("nan"))
    out = ["| rule | jobs | main wall [s] | main CPU [s] | CPU / wall |", "|---|---:|---:|---:|---:|"]
    for rule, (n, w, c) in sorted(acc.items(), key=lambda kv: -kv[1][1]):
        out.append(f"| {rule} | {n:.0f} | {w:.1f} | {c:.1f} | {c / w if w else 0:.2f} |")
    t0 = min(r["start_epoch"] for r in recs)
    events = sorted([(r["start_epoch"] - t0, 1) for r in recs] +
                    [(r["start_epoch"] - t0 + r["main_s"], -1) for r in recs])
    busy = defaultdict(float)
    level, last = 0, 0.0
    for t, step in events:
        busy[min(level, 2)] += t - last
        level, last = level + step, t
    span = max(last, 1e-9)
    cpu = sum(r.get("main_cpu_s", 0.0) for r in recs)
    out += ["", f"jobs in main at once, share of the {span:.0f} s from the first job's start to "
            f"the last one's end (run wall {wall:.0f} s): none {busy[0] / span:.0%}, one "
            f"{busy[1] / span:.0%}, two or more {busy[2] / span:.0%}; CPU of all jobs' main "
            f"{cpu:.0f} s = {cpu / (2 * span):.0%} of 2 cores over that span"]
    return "\n".join(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--areas", default="tiny", help="an area name, or 'default' for config.yaml's")
    ap.add_argument("--runs", default="cold,warm", help="cold, warm or both (comma-separated)")
    ap.add_argument("--keep", type=Path, help="clone into this folder and keep it")
    ap.add_argument("--kernels", type=int, default=0, help="print the N costliest kernels")
    args = ap.parse_args(argv)
    base = args.keep or Path(tempfile.mkdtemp(prefix="saropt_cold_"))
    clone = base / "saropt"
    if clone.exists():
        shutil.rmtree(clone)
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
    if (REPO / ".." / "shared").is_dir() and not (clone.parent / "shared").exists():
        (clone.parent / "shared").symlink_to((REPO / ".." / "shared").resolve())
    for kind in args.runs.split(","):
        profile = base / f"profile_{kind}.jsonl"
        profile.unlink(missing_ok=True)
        shutil.rmtree(clone / "results", ignore_errors=True)
        shutil.rmtree(clone / ".snakemake", ignore_errors=True)
        before = calibration_s()
        wall = run(clone, args.areas, profile)
        after = calibration_s()
        print(table(profile, wall, f"{args.areas}, {kind}"), "\n", flush=True)
        print(f"machine yardstick (calibration_s): {before:.2f} s before the run, "
              f"{after:.2f} s after\n", flush=True)
        if args.kernels:
            print(kernel_table(profile, args.kernels), "\n", flush=True)
        print(timeline_table(profile, wall), "\n", flush=True)
    if args.keep is None:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
