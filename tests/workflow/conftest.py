"""Workflow-layer fixtures: the tiny synthetic area's run, made once per session and shared by
every test that reads a finished tiny run (tests/workflow/test_end_to_end.py, the SICD and
product round trips), so the fast suite pays for it once."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT
from tests.workflow.test_end_to_end import E2E_TIMEOUT_S, snakemake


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
