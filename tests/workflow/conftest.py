"""Workflow-layer helpers (a snakemake call on the repository's workflow, the job counts of a
dry run) and fixtures: the tiny synthetic area's run, made once per session and shared by
every test that reads a finished tiny run (tests/workflow/test_end_to_end.py, the SICD and
product round trips), so the fast suite pays for it once."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT

#: wall-clock limit of the tiny end-to-end run [s]; it takes about a minute on 2 cores
E2E_TIMEOUT_S = 900


def snakemake(workdir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable, "-m", "snakemake",
        "--snakefile", str(REPO_ROOT / "Snakefile"),
        "--directory", str(workdir),
        "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def jobs_of(dry_run_output: str) -> dict[str, int]:
    """Parse snakemake's 'Job stats' table into {rule: count}."""
    jobs = {}
    for line in dry_run_output.splitlines():
        m = re.match(r"^([a-z_0-9]+)\s+(\d+)$", line.strip())
        if m and m.group(1) not in ("total",):
            jobs[m.group(1)] = int(m.group(2))
    return jobs


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The working directory of the tiny area run with the workflow's full default targets
    (``rule all``: summary, tables, figures, every cost's height map, DSM and cloud) on 2
    cores. Tests may add files to it (a report, a PLY) but must not change its results."""
    workdir = tmp_path_factory.mktemp("tiny_run")
    res = snakemake(
        workdir, "--cores", "2",
        "--config", "areas=[tiny]", f"area_dir={REPO_ROOT / 'config' / 'areas'}",
        timeout=E2E_TIMEOUT_S,
    )
    if res.returncode != 0:
        logs = "\n".join(p.read_text()[-3000:] for p in (workdir / "logs").rglob("*.log"))
        pytest.fail(f"tiny end-to-end run failed:\n{res.stderr[-6000:]}\n{logs[-6000:]}")
    return workdir


def pytest_collection_modifyitems(config, items):
    """With pytest-xdist (`-n 2 --dist loadgroup`, as .ci/run runs the fast suite), every
    test that reads the tiny run goes to one worker, so the session fixture runs once."""
    for item in items:
        if "tiny_run" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("tiny_run"))
