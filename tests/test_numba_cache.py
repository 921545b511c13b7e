"""saropt.numba_cache: kernels cached by their library code, shared between checkouts."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from saropt.code_digest import module_digest
from tests.conftest import REPO_ROOT

SRC = REPO_ROOT / "src"
#: a module whose kernel has an explicit signature (compiled, or loaded, on import)
KERNEL_MODULE = "saropt.scene.geometry"
#: a module it imports (a kernel there would be compiled into its callers), and one it does not
DEPENDENCY = Path("saropt") / "geodesy.py"
UNRELATED = Path("saropt") / "evaluation" / "stream.py"
#: compiles (or loads) the module's kernels, printing the compiles numba reports
PROBE = """
import json, sys
from numba.core import event
compiled = []
class L(event.Listener):
    def on_start(self, ev): compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev): pass
with event.install_listener("numba:compile", L()):
    import saropt.scene.geometry
print(json.dumps(compiled))
"""


def _copy_src(dst: Path) -> Path:
    shutil.copytree(SRC / "saropt", dst / "saropt", ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def _probe(src: Path, cache: Path | None) -> list[str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "SAROPT_NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")}
    env["PYTHONPATH"] = str(src)
    if cache is not None:
        env["SAROPT_NUMBA_CACHE_DIR"] = str(cache)
    res = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         env=env, timeout=300, cwd=src)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_module_digest_follows_the_modules_it_imports(tmp_path):
    src = _copy_src(tmp_path)
    root = src / "saropt"
    before = module_digest(KERNEL_MODULE, root=root)
    (src / UNRELATED).write_text((src / UNRELATED).read_text() + "\n# unrelated\n")
    assert module_digest(KERNEL_MODULE, root=root) == before
    (src / DEPENDENCY).write_text((src / DEPENDENCY).read_text() + "\n# a change\n")
    assert module_digest(KERNEL_MODULE, root=root) != before


def test_two_checkouts_share_the_cache_and_a_dependency_change_recompiles(tmp_path):
    """A second clone of the same code loads every kernel of the module from the shared
    folder (numba's own cache would compile them again: its folder is the clone's); after a
    change to a module the kernels import (not their own file: numba would load them
    stale), they compile again, into another folder."""
    cache = tmp_path / "cache"
    first, second = _copy_src(tmp_path / "a"), _copy_src(tmp_path / "b")
    compiled = _probe(first, cache)
    assert compiled, "the probe compiled nothing: geometry's poly_eval has a signature"
    assert _probe(second, cache) == []
    folders = sorted(p.name for p in cache.iterdir())
    assert folders and all(name.startswith("saropt.") for name in folders)
    (second / DEPENDENCY).write_text((second / DEPENDENCY).read_text() + "\n# a change\n")
    assert sorted(_probe(second, cache)) == sorted(compiled)
    assert len(list(cache.iterdir())) > len(folders)


def test_without_the_variable_numba_keeps_its_own_cache(tmp_path):
    src = _copy_src(tmp_path)
    assert _probe(src, None)
    assert list((src / "saropt" / "scene" / "__pycache__").glob("geometry.*.nbi"))


def test_a_kernel_outside_saropt_keeps_numbas_own_cache(tmp_path):
    """The locator named to numba hands every other package's kernel to numba's locators."""
    (tmp_path / "other.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1\n")
    env = {**os.environ, "SAROPT_NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(SRC), str(tmp_path)])}
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("NUMBA_CACHE_LOCATOR_CLASSES", None)
    res = subprocess.run([sys.executable, "-c", "import saropt, other; print(other.f(1))"],
                         capture_output=True, text=True, env=env, timeout=300, cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.strip() == "2", res.stderr[-3000:]
    assert list((tmp_path / "__pycache__").glob("other.f-*.nbi"))
