"""The workflow on a real Slurm: a single-node cluster on localhost (tests/cluster/
start_slurm.sh) and Snakemake's Slurm executor plugin with profiles/slurm.

Skipped, with the reason, when Slurm cannot start here (not root, no apt-get, a daemon
refusing to start) or the plugin is not installed (``pip install -e ".[cluster]"``). Every
snakemake call runs under ``timeout -k`` because snakemake traps SIGTERM.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.conftest import REPO_ROOT

pytestmark = [pytest.mark.slow, pytest.mark.workflow]

CLUSTER_DIR = REPO_ROOT / "tests" / "cluster"
SLURM_PROFILE = REPO_ROOT / "profiles" / "slurm"
#: start_slurm.sh on a bare machine: apt-get ~15-30 s, daemons ~1 s [s]
START_TIMEOUT_S = 300
#: a 2-rule toy run takes ~47 s (two Slurm jobs of ~6 s plus 5 s status delays) [s]
TOY_TIMEOUT_S = 300
#: the tiny area on Slurm: every rule is one Slurm job starting its own snakemake [s]
TINY_TIMEOUT_S = 1800
#: tile size giving 6 tiles on the tiny area [px]
TINY_TILE_PX = 128
#: what both tiny runs make: the summary, which every stage's figures feed
TINY_TARGET = "results/tiny/summary.json"
#: relative difference allowed between Slurm and local summary figures: the same code on
#: the same machine; only thread scheduling inside numba kernels can reorder float sums
SUMMARY_RTOL = 1e-9
#: the test runs poll Slurm every this many seconds (Snakemake's default, 10 s, kept by the
#: shipped profile for real clusters, made every job of the tiny run's chain wait ~5 s for
#: its end to be seen); the one-node cluster here answers squeue at once [s]
STATUS_CHECK_S = "2"


def _slurm_running() -> bool:
    if not shutil.which("sinfo"):
        return False
    res = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True, timeout=10)
    return res.returncode == 0 and any(s.startswith(("idle", "mix", "alloc")) for s in res.stdout.split())


@pytest.fixture(scope="session")
def slurm():
    """A running local Slurm; started here (and stopped afterwards) when it is not up."""
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        pytest.skip('snakemake-executor-plugin-slurm not installed (pip install -e ".[cluster]")')
    started = False
    if not _slurm_running():
        try:
            res = subprocess.run(["bash", str(CLUSTER_DIR / "start_slurm.sh")], capture_output=True,
                                 text=True, timeout=START_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            pytest.skip(f"local Slurm did not start within {START_TIMEOUT_S} s")
        if res.returncode != 0:
            pytest.skip(f"local Slurm cannot start here: {(res.stderr or res.stdout).strip()[-1500:]}")
        started = True
    yield
    if started:
        subprocess.run(["bash", str(CLUSTER_DIR / "stop_slurm.sh")], capture_output=True, timeout=60)


def _die_with_parent() -> None:
    """In the child: SIGTERM when the test process dies (Linux PR_SET_PDEATHSIG), so a killed
    test leaves no snakemake behind (`timeout` passes the signal on, then SIGKILLs)."""
    import ctypes
    import signal

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def run_snakemake(workdir: Path, *args: str, snakefile: Path, timeout_s: int, env=None) -> subprocess.CompletedProcess:
    """snakemake under `timeout -k 30` (it traps SIGTERM and would otherwise hang on), ended
    with the test process if that is killed."""
    cmd = ["timeout", "-k", "30", str(timeout_s), sys.executable, "-m", "snakemake",
           "--snakefile", str(snakefile), "--directory", str(workdir), *args]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s + 60,
                          env={**os.environ, **(env or {})}, preexec_fn=_die_with_parent)

#: what a workflow run reads from the checkout (copied once per test, see snapshot_code)
CODE_PATHS = ("Snakefile", "workflow", "config", "src", "resources")


def snapshot_code(dst: Path) -> tuple[Path, dict]:
    """Copy the workflow and library to ``dst`` so that every run of a test uses the same
    code even while the checkout changes; returns the Snakefile and the environment
    (PYTHONPATH first on the copy's src, which Slurm jobs inherit through --export=ALL)."""
    dst.mkdir(parents=True, exist_ok=True)
    for name in CODE_PATHS:
        src = REPO_ROOT / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        elif src.is_file():
            shutil.copy2(src, dst / name)
    env = {"PYTHONPATH": os.pathsep.join([str(dst / "src"), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    return dst / "Snakefile", env



TOY_SNAKEFILE = """
rule all:
    input: "results/b.txt"

rule a:
    output: "results/a.txt"
    threads: 1
    resources: mem_mb=200, runtime=5
    shell: "echo SLURM_JOB_ID=$SLURM_JOB_ID > {output}"

rule b:
    input: "results/a.txt"
    output: "results/b.txt"
    threads: 1
    resources: mem_mb=200, runtime=5
    shell: "cat {input} > {output}; echo SLURM_JOB_ID=$SLURM_JOB_ID >> {output}"
"""


def test_toy_workflow_runs_as_slurm_jobs(slurm, tmp_path):
    """profiles/slurm submits each rule as its own Slurm job and sees them finish."""
    snakefile = tmp_path / "Snakefile"
    snakefile.write_text(TOY_SNAKEFILE)
    res = run_snakemake(tmp_path, "--profile", str(SLURM_PROFILE), "--seconds-between-status-checks",
                        STATUS_CHECK_S, snakefile=snakefile, timeout_s=TOY_TIMEOUT_S)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    ids = [line.split("=", 1)[1] for line in (tmp_path / "results" / "b.txt").read_text().split()]
    assert len(ids) == 2 and all(i.isdigit() for i in ids) and ids[0] != ids[1], ids


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


#: summary keys that measure the run itself rather than its results (wall time, memory)
VOLATILE_KEYS = ("seconds", "time", "runtime", "elapsed", "memory", "mem_", "rss")


def compare_summaries(local: dict, slurm_: dict) -> list[str]:
    """Differences between two summary.json figures (volatile run measures ignored)."""
    a, b = _flatten(local), _flatten(slurm_)
    problems = [f"{k}: only in one run" for k in sorted(set(a) ^ set(b))]
    for k in sorted(set(a) & set(b)):
        if any(v in k.lower() for v in VOLATILE_KEYS):
            continue
        x, y = a[k], b[k]
        if isinstance(x, float) or isinstance(y, float):
            if not (x is not None and y is not None and math.isclose(x, y, rel_tol=SUMMARY_RTOL, abs_tol=1e-12)):
                problems.append(f"{k}: local {x!r} != slurm {y!r}")
        elif x != y:
            problems.append(f"{k}: local {x!r} != slurm {y!r}")
    return problems


def test_tiny_area_on_slurm_equals_local(slurm, tmp_path):
    """The unchanged workflow, submitted to Slurm, gives the local run's summary.json."""
    # one cost and 128 px tiles: several tiles per job kind on the 200 x 300 px area, in
    # minutes (nested overrides in a file: --config parses values inside a mapping as strings)
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text(yaml.safe_dump({
        "areas": ["tiny"], "area_dir": str(tmp_path / "code" / "config" / "areas"),
        "matching": {"costs": ["census"]}, "tiling": {"tile_size_px": TINY_TILE_PX}}))
    snakefile, env = snapshot_code(tmp_path / "code")  # both runs: the same code
    # and the same numba cache, so the second run does not compile the kernels again (the
    # shared one of saropt.numba_cache, which tests/conftest.py sets; else this one)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba_cache")
    # the summary only: every stage's figures, without the products and figures after them
    # (orthoimages, filled DSM, report tables), which the Slurm run would not test further
    common = ("--configfile", str(snakefile.parent / "config" / "config.yaml"), str(overlay),
              "--", TINY_TARGET)
    local_dir, slurm_dir = tmp_path / "local", tmp_path / "slurm"
    res = run_snakemake(local_dir, "--cores", "2", *common, snakefile=snakefile, timeout_s=TINY_TIMEOUT_S, env=env)
    if res.returncode != 0:
        logs = "\n".join(p.read_text() for p in (local_dir / "logs").rglob("*.log"))
        if "NotImplementedError" in res.stdout + res.stderr + logs:
            pytest.skip("the tiny area does not run end to end yet (a rule script is a placeholder)")
        pytest.fail(f"local run of the tiny area failed:\n{(res.stdout + res.stderr)[-4000:]}")
    res = run_snakemake(slurm_dir, "--profile", str(SLURM_PROFILE), "--seconds-between-status-checks",
                        STATUS_CHECK_S, *common,
                        snakefile=snakefile, timeout_s=TINY_TIMEOUT_S, env=env)
    assert res.returncode == 0, (res.stdout + res.stderr)[-6000:]
    # every job went through sbatch (the plugin logs each submission), tiles among them
    submitted = (res.stdout + res.stderr).count("has been submitted with SLURM jobid")
    assert submitted >= 10, f"only {submitted} Slurm submissions"
    local = json.loads((local_dir / "results" / "tiny" / "summary.json").read_text())
    on_slurm = json.loads((slurm_dir / "results" / "tiny" / "summary.json").read_text())
    assert on_slurm["matching"]["census"]["tiles"]["count"] > 1
    problems = compare_summaries(local, on_slurm)
    assert not problems, "\n".join(problems[:40])


def test_stop_slurm_leaves_daemons_it_did_not_start_alone(tmp_path):
    """Issue 17 item 8: without start_slurm.sh's list of what it started, stop_slurm.sh
    stops nothing (it used to kill whatever the PID files named)."""
    res = subprocess.run(["bash", str(CLUSTER_DIR / "stop_slurm.sh")], capture_output=True, text=True,
                         timeout=30, env={**os.environ, "SAROPT_SLURM_STARTED": str(tmp_path / "none")})
    assert res.returncode == 0, res.stderr
    assert "started nothing" in res.stdout
