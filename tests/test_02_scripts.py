"""Workflow scripts: thin, importable, and runnable by Snakemake's ``script:`` directive.

Snakemake prepends its own preamble to a script, so a ``from __future__`` import in it is a
SyntaxError at run time (it must be the first statement). Scripts keep their logic in
``main(snakemake)`` under ``if "snakemake" in globals():`` so tests can import them.
"""

from __future__ import annotations

import ast
import re

import pytest

from conftest import REPO_ROOT

RULE_FILES = sorted((REPO_ROOT / "workflow" / "rules").glob("*.smk"))
SCRIPT_NAMES = sorted(
    {m for f in RULE_FILES for m in re.findall(r'script:\s*\n\s*"\.\./scripts/([\w]+\.py)"', f.read_text())}
)


def test_rules_name_scripts():
    assert SCRIPT_NAMES, "no script: directives found in workflow/rules"


@pytest.mark.parametrize("name", SCRIPT_NAMES)
def test_script_exists_and_has_no_future_import(name):
    path = REPO_ROOT / "workflow" / "scripts" / name
    assert path.is_file(), f"rule script {path} is missing"
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "__future__":
            pytest.fail(f"{path}:{node.lineno}: 'from __future__' breaks Snakemake's script: preamble")
