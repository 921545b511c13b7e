"""Workflow scripts: thin, importable, and runnable by Snakemake's ``script:`` directive.

Snakemake prepends its own preamble to a script, so a ``from __future__`` import in it is a
SyntaxError at run time (it must be the first statement). Scripts keep their logic in
``main(snakemake)`` under ``if "snakemake" in globals():`` so tests can import them.
"""

from __future__ import annotations

import ast
import re

import pytest

from tests.conftest import REPO_ROOT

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


#: lines of code a rule script may hold (a thin wrapper: read, call one entry point, write)
MAX_SCRIPT_LINES = 60
ALL_SCRIPTS = sorted((REPO_ROOT / "workflow" / "scripts").glob("*.py"))


@pytest.mark.parametrize("path", ALL_SCRIPTS, ids=lambda p: p.name)
def test_script_defines_only_main_and_constants(path):
    """Issue 14: the logic is in the library; a script maps snakemake onto one entry point.
    At module level: a docstring, imports, UPPER_CASE constants, ``def main(snakemake)``
    and the ``if "snakemake" in globals(): main(snakemake)`` guard, nothing else; no
    sys.path tricks, no import of another script."""
    text = path.read_text()
    tree = ast.parse(text, filename=str(path))
    for node in tree.body:
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue  # docstring
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            assert not any(n.startswith("_") or n in {"sys"} for n in names), \
                f"{path.name}:{node.lineno} imports {names}"
            continue
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            assert all(isinstance(t, ast.Name) and t.id.isupper() for t in targets), \
                f"{path.name}:{node.lineno}: module-level assignment that is not a constant"
            continue
        if isinstance(node, ast.FunctionDef):
            assert node.name == "main", f"{path.name}:{node.lineno}: def {node.name} belongs in the library"
            continue
        if isinstance(node, ast.If) and "snakemake" in ast.unparse(node.test):
            continue
        pytest.fail(f"{path.name}:{node.lineno}: {type(node).__name__} at module level")
    assert "sys.path" not in text
    code = [ln for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    assert len(code) <= MAX_SCRIPT_LINES, f"{path.name}: {len(code)} lines"


@pytest.mark.parametrize("path", ALL_SCRIPTS, ids=lambda p: p.name)
def test_script_runs_main_through_run_rule(path):
    """Issue 16: a failing rule writes its exception, with the traceback, to its log."""
    assert "run_rule(main, snakemake)" in path.read_text(), f"{path.name} calls main directly"


def test_run_rule_logs_the_traceback_and_reraises(tmp_path):
    from types import SimpleNamespace

    from saropt.errors import InputError
    from saropt.io.logs import run_rule

    log = tmp_path / "rule.log"

    def main(snakemake):
        raise InputError("the SAR is blank", path="sar.tif", field="pixels")

    with pytest.raises(InputError):
        run_rule(main, SimpleNamespace(log=[str(log)], rule="preprocess"))
    text = log.read_text()
    assert "preprocess failed" in text and "Traceback" in text and "sar.tif" in text


def test_every_script_rule_reruns_when_its_library_code_changes():
    """Issue 17 item 6: each rule running a script carries ``code=library_code(<its
    script>)`` in its params (saropt.code_digest), so a change to the library code it imports
    reruns it, as a change to the script does."""
    missing = []
    for path in RULE_FILES:
        text = path.read_text()
        for block in re.split(r"\n\s*(?:rule|checkpoint) \w+:", text)[1:]:
            script = re.search(r'script:\s*\n\s*"\.\./scripts/([\w]+\.py)"', block)
            if script and f'code=library_code("{script.group(1)}")' not in block:
                missing.append(f"{path.name}: {script.group(1)}")
    assert not missing, missing
