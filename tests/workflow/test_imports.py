"""The library's import graph (issue 14): no cycle, counting imports inside functions too,
and no module importing another module's private names."""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import REPO_ROOT

SRC = REPO_ROOT / "src"


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted((SRC / "saropt").rglob("*.py")):
        parts = list(p.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(mod: str, path: Path, modules: dict):
    """[(imported module, names, line)] of every import in ``path`` (at any depth)."""
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names if a.name.startswith("saropt")]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            if not base.startswith("saropt"):
                continue
            names = [a.name for a in node.names]
            # 'from saropt.pkg import module' imports the module
            subs = [f"{base}.{n}" for n in names if f"{base}.{n}" in modules]
            out += [(s, [], node.lineno) for s in subs]
            rest = [n for n in names if f"{base}.{n}" not in modules]
            if rest:
                out.append((base, rest, node.lineno))
    return out


def _graph():
    modules = _modules()
    edges, private = {m: set() for m in modules}, []
    for mod, path in modules.items():
        for target, names, line in _imports(mod, path, modules):
            if target in modules and target != mod:
                edges[mod].add(target)
            for n in names:
                if n.startswith("_") and not n.startswith("__") and target != mod:
                    private.append(f"{path.relative_to(REPO_ROOT)}:{line} imports {target}.{n}")
    return edges, private


def _cycles(edges) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def _without_package_inits(edges):
    """A package's __init__ re-exporting its submodules is not a cycle with them: drop the
    edges from a package to its own submodules."""
    return {m: {t for t in ts if not t.startswith(m + ".")} for m, ts in edges.items()}


def test_no_import_cycles():
    edges, _ = _graph()
    cycles = _cycles(_without_package_inits(edges))
    assert not cycles, "import cycles (function-level imports count):\n" + "\n".join(
        " <-> ".join(c) for c in cycles)


def test_no_private_imports_across_modules():
    _, private = _graph()
    assert not private, "private names imported from other modules:\n" + "\n".join(private)


def test_public_api_names_resolve_and_import_lazily():
    """``saropt.__all__`` (about a dozen and a half names: sensor models, RPC files, the RPC
    fit, adjustment, matcher, reconstruction, evaluation) all resolve; ``import saropt``
    itself imports none of the heavy modules (numba, matplotlib)."""
    import subprocess
    import sys

    code = ("import sys, saropt; assert 'numba' not in sys.modules and 'matplotlib' not in "
            "sys.modules, sorted(m for m in sys.modules if m.startswith(('numba', 'matplotlib')))"
            "; [getattr(saropt, n) for n in saropt.__all__]; print(len(saropt.__all__))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 12


def test_no_test_file_imports_another():
    """The test tree's rule (README "Tests"): shared builders live in a package's
    ``conftest.py`` or a helper module, never in a ``test_*.py`` another file imports (pytest
    would collect its tests twice over and a fixture change would ripple unseen)."""
    import ast

    tests_root = REPO_ROOT / "tests"
    offenders = []
    for path in sorted(tests_root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f"{path.relative_to(REPO_ROOT)}: {n}" for n in names
                          if n.startswith("tests.") and n.rsplit(".", 1)[-1].startswith("test_")]
    assert not offenders, offenders
