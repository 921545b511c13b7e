"""saropt.code_digest: the digest of the library modules a rule's script imports, read
statically, changes with each of them (direct, transitive, relative, lazy and
function-level imports) and only with them."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from saropt.code_digest import library_digest, library_modules
from tests.conftest import REPO_ROOT

#: a small package: the script imports a.b (which imports .c relatively and d in a
#: function), and the lazy name ``pkg.E`` of module pkg.e; pkg.unused is imported by none
PACKAGE = {
    "__init__.py": 'from pkg.lazy_names import lazy\n_API = {"E": "pkg.e"}\n',
    "lazy_names.py": "def lazy():\n    pass\n",
    "a/__init__.py": "",
    "a/b.py": "from .c import C\n\ndef f():\n    from pkg import d\n    return d\n",
    "a/c.py": "C = 1\n",
    "d.py": "import numpy\nD = 2\n",
    "e.py": "E = 3\n",
    "unused.py": "U = 4\n",
}
SCRIPT = "import os\nfrom pkg.a.b import f\n\ndef main():\n    from pkg import E\n    return E\n"


def _package(tmp_path: Path) -> tuple[Path, Path]:
    root = tmp_path / "pkg"
    for name, text in PACKAGE.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    return script, root


def test_modules_follow_every_kind_of_import(tmp_path):
    script, root = _package(tmp_path)
    assert set(library_modules(script, "pkg", root)) == {
        "pkg", "pkg.lazy_names", "pkg.a", "pkg.a.b", "pkg.a.c", "pkg.d", "pkg.e"}


@pytest.mark.parametrize("module", ["a/c.py", "a/b.py", "d.py", "e.py", "__init__.py",
                                    "a/__init__.py", "lazy_names.py"])
def test_digest_changes_with_each_imported_module(tmp_path, module):
    script, root = _package(tmp_path)
    before = library_digest(script, "pkg", root)
    (root / module).write_text((root / module).read_text() + "# changed\n")
    assert library_digest(script, "pkg", root) != before


def test_digest_ignores_modules_not_imported_and_the_folder(tmp_path):
    script, root = _package(tmp_path)
    before = library_digest(script, "pkg", root)
    (root / "unused.py").write_text("U = 5\n")
    (root / "new.py").write_text("N = 6\n")
    assert library_digest(script, "pkg", root) == before
    moved = tmp_path / "moved"
    script2, root2 = _package(moved)
    assert library_digest(script2, "pkg", root2) == before


def test_real_scripts_digest_the_modules_they_run():
    """The adjustment's script runs saropt.adjustment.pair and what it imports, not the
    scene generator; the scene generator's runs the renderer."""
    adjust = library_modules(REPO_ROOT / "workflow" / "scripts" / "adjust_optical_rpc.py")
    assert {"saropt.adjustment.pair", "saropt.adjustment.estimate", "saropt.io.logs",
            "saropt.sensors.rpc"} <= set(adjust)
    assert not any(m.startswith("saropt.scene") for m in adjust), sorted(adjust)
    scene = library_modules(REPO_ROOT / "workflow" / "scripts" / "generate_scene.py")
    assert "saropt.scene.sar_render" in scene


def test_snakemake_reruns_a_rule_whose_library_changed(tmp_path):
    """The mechanism with the real Snakemake: a rule with ``params: code=`` of the digest
    reruns when a module its script imports changes, and not for an unrelated one."""
    script, root = _package(tmp_path)
    (tmp_path / "script.py").write_text(
        'from pkg.a.b import f\nopen(snakemake.output[0], "w").write("done")\n')
    (tmp_path / "Snakefile").write_text(textwrap.dedent(f"""
        from saropt.code_digest import library_digest
        rule r:
            output: "out.txt"
            params: code=library_digest("script.py", "pkg", {str(root)!r})
            script: "script.py"
        """))

    def plan() -> str:
        res = subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1", "-n"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
        return res.stdout + res.stderr

    done = subprocess.run([sys.executable, "-m", "snakemake", "--cores", "1"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "Nothing to be done" in plan()
    (root / "unused.py").write_text("U = 5\n")
    assert "Nothing to be done" in plan()
    (root / "a" / "c.py").write_text("C = 2\n")
    assert "params" in plan().lower()
