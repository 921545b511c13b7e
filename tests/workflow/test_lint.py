"""``snakemake --lint`` (issue 17 item 6): every lint left is one of the explained ones
below, so a new kind of lint fails here."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import REPO_ROOT

pytestmark = pytest.mark.workflow

#: lint title -> why it stays
EXPLAINED_LINTS = {
    "Specify a conda environment or container for each rule.":
        "every rule runs saropt's own scripts in the environment where the saropt package is "
        "installed (pip install -e .; README Quick start), so there is no per-rule software "
        "to pin; a conda env or container would duplicate pyproject.toml's dependencies",
    "Mixed rules and functions in same snakefile.":
        "products.smk, tiles.smk and validation.smk keep the input functions of their own rules beside "
        "them (moving them into common.smk is their owners' call)",
}
#: rule files allowed to mix rules and functions
MIXED_FILES = {"products.smk", "tiles.smk", "validation.smk"}
#: wall-clock limit of the lint [s]
LINT_TIMEOUT_S = 300


def test_only_explained_lints_remain():
    res = subprocess.run([sys.executable, "-m", "snakemake", "--lint", "--config", "areas=[tiny]"],
                         cwd=REPO_ROOT, capture_output=True, text=True, timeout=LINT_TIMEOUT_S)
    text = res.stdout + res.stderr
    assert "Lints for" in text or res.returncode == 0, text[-3000:]
    titles, mixed, current = set(), set(), None
    for line in text.splitlines():
        if line.startswith("Lints for"):
            current = line
        m = re.match(r"^    \* (.+):$", line)
        if m:
            titles.add(m.group(1))
            if m.group(1).startswith("Mixed rules"):
                mixed.add(current.rstrip(":").rsplit("/", 1)[-1])
    assert titles <= set(EXPLAINED_LINTS), titles - set(EXPLAINED_LINTS)
    assert mixed <= MIXED_FILES, mixed
