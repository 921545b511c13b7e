"""The digest of the library code a rule's script runs, so a change to it reruns the rule.

Snakemake reruns a job when its script changes (the ``code`` rerun trigger), but the
scripts are thin: the work is in :mod:`saropt`, and a change there would leave every result
looking current. Each rule therefore carries ``params: code=...``, the digest of the saropt
modules its script imports, directly or through other saropt modules; a changed digest is a
changed parameter, which Snakemake's ``params`` trigger reruns.

The import graph is read statically (:mod:`ast`), never by importing: every ``import`` and
``from ... import`` anywhere in a module (function-level imports included, as the scripts and
the lazy modules use them), relative imports resolved, and a package's PEP 562 lazy names
(:func:`saropt.lazy.lazy_api`: a ``{name: "module"}`` dictionary in its ``__init__``)
followed to the module that defines them. Importing a submodule also runs its parents'
``__init__``, so those are part of the closure. Files other than Python modules (package
data: the geoid grid, the schemas) are not hashed.
"""

from __future__ import annotations

import ast
import hashlib
import os
from functools import lru_cache
from pathlib import Path

#: hex digits of the digest kept in the parameter (64 bits: collisions are not a concern)
DIGEST_HEX_DIGITS = 16


def package_root(package: str = "saropt") -> Path:
    """The folder holding ``package`` (its ``__init__.py``), found without importing it."""
    import importlib.util

    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(f"package {package!r} not found on sys.path")
    return Path(next(iter(spec.submodule_search_locations)))


def _module_file(name: str, package: str, root: Path) -> Path | None:
    """The file of module ``name`` (dotted, under ``package`` at ``root``), None if absent."""
    parts = name.split(".")
    if parts[0] != package:
        return None
    base = root.joinpath(*parts[1:])
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def _lazy_names(tree: ast.Module) -> dict[str, str]:
    """A package ``__init__``'s lazy names: every module-level ``{str: str}`` dictionary."""
    names: dict[str, str] = {}
    for node in tree.body:
        value = node.value if isinstance(node, (ast.Assign, ast.AnnAssign)) else None
        if isinstance(value, ast.Dict) and value.keys and all(
                isinstance(k, ast.Constant) and isinstance(k.value, str)
                and isinstance(v, ast.Constant) and isinstance(v.value, str)
                for k, v in zip(value.keys, value.values)):
            names.update({k.value: v.value for k, v in zip(value.keys, value.values)})  # type: ignore[union-attr,attr-defined]
    return names


def _parse(path: Path) -> ast.Module:
    """The syntax tree of ``path``, parsed once per version of the file."""
    stat = path.stat()
    return _parse_version(path, stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=None)
def _parse_version(path: Path, mtime_ns: int, size: int) -> ast.Module:
    return ast.parse(path.read_bytes(), filename=str(path))


def _parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _statements(body: list[ast.stmt]):
    """Every statement of ``body`` and of the blocks nested in it (functions, classes,
    ``if`` / ``try`` / ``with`` / loops); imports are statements, so expressions are skipped."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                yield from _statements(block)


def _imports(tree: ast.Module, current: str | None, is_package: bool) -> list[tuple[str, str | None]]:
    """(module, imported name or None) of every import in ``tree``; ``current`` is the
    dotted name of the module holding it (None for a script: no relative imports)."""
    found: list[tuple[str, str | None]] = []
    for node in _statements(tree.body):
        if isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if current is None:
                    continue
                anchor = current.split(".")
                drop = node.level - 1 if is_package else node.level
                anchor = anchor[:len(anchor) - drop] if drop else anchor
                module = ".".join(anchor + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found += [(module, alias.name) for alias in node.names]
    return found


def _direct(current: str | None, path: Path, package: str, root: Path) -> list[str]:
    """The modules of ``package`` that module ``current`` (file ``path``; None: a script)
    imports directly, its parent packages included."""
    stat = path.stat()
    return list(_direct_version(current, path, package, root, stat.st_mtime_ns, stat.st_size))


@lru_cache(maxsize=None)
def _direct_version(current: str | None, path: Path, package: str, root: Path,
                    mtime_ns: int, size: int) -> tuple[str, ...]:
    tree = _parse(path)
    is_package = path.name == "__init__.py"
    wanted: list[str] = []
    for module, name in _imports(tree, current, is_package):
        wanted.append(module)
        if name is not None:
            wanted.append(f"{module}.{name}")            # from pkg import submodule
            init = _module_file(module, package, root)
            if init is not None and init.name == "__init__.py":
                target = _lazy_names(_parse(init)).get(name)
                if target:
                    wanted.append(target)                # from pkg import lazy_name
    if current is not None:
        wanted += _parents(current)
    found: list[str] = []
    for module in wanted:
        for name in [*_parents(module), module]:
            if name not in found and _module_file(name, package, root) is not None:
                found.append(name)
    return tuple(found)


def _closure(current: str | None, path: Path, package: str, root: Path,
             seen: dict[str, Path]) -> dict[str, Path]:
    """``seen`` plus every ``package`` module that module ``current`` (file ``path``; None: a
    script) imports, directly or not: dotted name -> file, sorted."""
    todo: list[tuple[str | None, Path]] = [(current, path)]
    while todo:
        current, path = todo.pop()
        for name in _direct(current, path, package, root):
            if name not in seen:
                file = _module_file(name, package, root)
                assert file is not None
                seen[name] = file
                todo.append((name, file))
    return dict(sorted(seen.items()))


def _digest(modules: dict[str, Path]) -> str:
    """Digest of the modules' names and bytes."""
    sha = hashlib.sha256()
    for name, path in modules.items():
        sha.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return sha.hexdigest()[:DIGEST_HEX_DIGITS]


def library_modules(script: str | os.PathLike, package: str = "saropt",
                    root: str | os.PathLike | None = None) -> dict[str, Path]:
    """The modules of ``package`` that running ``script`` imports: dotted name -> file."""
    pkg_root = Path(root) if root is not None else package_root(package)
    return _closure(None, Path(script), package, pkg_root, {})


def library_digest(script: str | os.PathLike, package: str = "saropt",
                   root: str | os.PathLike | None = None) -> str:
    """Digest of the ``package`` modules ``script`` imports (names and bytes), for a rule's
    ``params: code=``: it changes when any of them changes, and only then."""
    return _digest(library_modules(script, package, root))


def module_digest(name: str, package: str = "saropt",
                  root: str | os.PathLike | None = None) -> str:
    """Digest of module ``name`` (dotted, in ``package``) and of the ``package`` modules it
    imports, directly or not (names and bytes): what a numba kernel compiled from it can
    depend on (the kernels it calls, the constants it reads), for
    :mod:`saropt.numba_cache`."""
    pkg_root = Path(root) if root is not None else package_root(package)
    file = _module_file(name, package, pkg_root)
    if file is None:
        raise ModuleNotFoundError(f"module {name!r} not found under {pkg_root}")
    return _digest(_closure(name, file, package, pkg_root, {name: file}))
