"""Peak memory of the preprocess job on study areas of two sizes (issue 8), before and after.

Runs ``saropt.preprocess.files.preprocess_pair`` (older commits: ``workflow/scripts/preprocess.py``'s ``run()``) in a fresh process under ``/usr/bin/time -v``
(peak resident set: "Maximum resident set size"; user + system CPU time, steadier than the
wall clock on a shared machine) on each area's scene folder, from this
checkout and, with ``--baseline-src``, from another source tree (e.g. an older commit
unpacked by ``git archive <commit> src workflow/scripts | tar -x -C DIR``), and checks that
both write the same files byte for byte (summary figures compared without ``seconds``).

    python tools/benchmarks/preprocess_memory.py --workdir /tmp/pp_bench \\
        --area munich=/tmp/scale/munich/results/munich/scene \\
        --area munich_4x=/tmp/scale/munich_4x/results/munich_4x/scene \\
        --area-dir /tmp/scale/areas --baseline-src /tmp/pp_bench/orig

Prints one line per run and writes WORKDIR/preprocess_memory.json.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import re
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
INPUTS = {"sar": "sar.tif", "sar_annotation": "sar.xml", "optical": "optical.tif",
          "tie_points": "tie_points.csv", "check_points": "check_points.csv"}
OUTPUTS = {**INPUTS, "summary": "summary_part.json"}

DRIVER = """
import importlib.util, json, sys
src, script, args = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
sys.path.insert(0, src)
try:  # the library entry point (issue 14), else an older commit's script run()
    from saropt.preprocess.files import preprocess_pair
except ImportError:
    spec = importlib.util.spec_from_file_location("preprocess_script", script)
    mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)
    mod.run(args["inp"], args["out"], args["cfg"], args["area"])
else:
    preprocess_pair(args["inp"], args["out"], area=args["area"], cfg=args["cfg"])
"""


def run_once(src: Path, scene: Path, out: Path, cfg: dict, area: dict) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    args = {"inp": {k: str(scene / v) for k, v in INPUTS.items()},
            "out": {k: str(out / v) for k, v in OUTPUTS.items()}, "cfg": cfg, "area": area}
    script = src.parent / "workflow" / "scripts" / "preprocess.py"
    cmd = ["/usr/bin/time", "-v", sys.executable, "-c", DRIVER, str(src), str(script),
           json.dumps(args)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"preprocess failed ({src}):\n{res.stderr[-3000:]}")
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", res.stderr).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", res.stderr).group(1)
    parts = [float(p) for p in wall.split(":")]
    seconds = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
    cpu = sum(float(re.search(rf"{k} time \(seconds\): ([\d.]+)", res.stderr).group(1))
              for k in ("User", "System"))
    return {"max_rss_mb": rss_kb / 1024, "wall_s": seconds, "cpu_s": cpu}


def same_outputs(a: Path, b: Path) -> dict:
    same = {v: filecmp.cmp(a / v, b / v, shallow=False) for v in OUTPUTS.values()
            if v != "summary_part.json"}
    sa = json.loads((a / "summary_part.json").read_text())["preprocess"]
    sb = json.loads((b / "summary_part.json").read_text())["preprocess"]
    sa.pop("seconds")
    sb.pop("seconds")
    same["summary_part.json (without seconds)"] = sa == sb
    return same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--area", action="append", required=True, help="NAME=SCENE_DIR")
    ap.add_argument("--area-dir", type=Path, default=REPO / "config" / "areas")
    ap.add_argument("--baseline-src", type=Path, help="a source tree with src/ and workflow/scripts/")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    cfg = yaml.safe_load((REPO / "config" / "config.yaml").read_text())["preprocess"]
    trees = {"this checkout": REPO / "src"}
    if args.baseline_src:
        trees = {"baseline": args.baseline_src / "src", **trees}
    report = []
    for spec in args.area:
        name, scene = spec.split("=", 1)
        area = yaml.safe_load((args.area_dir / f"{name}.yaml").read_text())
        for rep in range(args.repeat):
            outs = {}
            for label, src in trees.items():
                out = args.workdir / name / label.replace(" ", "_")
                m = run_once(src, Path(scene), out, cfg, area)
                outs[label] = out
                row = {"area": name, "study_px": area["study"]["rows"] * area["study"]["cols"],
                       "code": label, "repeat": rep, **m}
                report.append(row)
                print(f"{name:12s} {label:14s} max_rss {m['max_rss_mb']:7.1f} MB  "
                      f"wall {m['wall_s']:6.2f} s  cpu {m['cpu_s']:6.2f} s", flush=True)
            if len(outs) == 2:
                same = same_outputs(*outs.values())
                report.append({"area": name, "repeat": rep, "identical": same})
                print(f"{name:12s} outputs identical: {all(same.values())} {same}", flush=True)
    args.workdir.mkdir(parents=True, exist_ok=True)
    (args.workdir / "preprocess_memory.json").write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
