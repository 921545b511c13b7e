"""numba's on-disk cache keyed on everything a kernel depends on, shareable between checkouts.

numba's own cache (``cache=True``) checks only the source file of the cached function: a
kernel that calls a kernel of another module, or reads a constant from one, is loaded stale
from the cache after that other module changes (numba's documented limitation). In a fresh
clone that cannot happen (nothing is cached yet), which is also why a fresh clone, as CI
checks out, compiles every kernel again: the cache lives in the clone's ``__pycache__``, or
under ``NUMBA_CACHE_DIR`` in a folder named after the clone's absolute path.

With the environment variable :data:`CACHE_ENV` naming a folder, :func:`install` (called on
``import saropt``) puts :class:`LibraryCacheLocator` first among numba's cache locators for
the kernels of saropt: a kernel of module ``m`` is cached in ``{folder}/{m}-{digest}``,
``digest`` covering ``m`` and every saropt module it imports, directly or not
(:func:`saropt.code_digest.module_digest`). So a change to any of them compiles the kernel
again, an unchanged kernel loads from the cache in any checkout (two clones of one commit
share it), and two versions of the code never share a file. Without the variable nothing
changes (numba's own locators, no import of numba here). ``.ci/run`` sets it; a user may.
"""

from __future__ import annotations

import logging
import os
from functools import lru_cache
from pathlib import Path

log = logging.getLogger(__name__)

#: environment variable naming the shared cache folder (unset: numba's own cache)
CACHE_ENV = "SAROPT_NUMBA_CACHE_DIR"
#: the package whose kernels the locator serves
PACKAGE = "saropt"


@lru_cache(maxsize=None)
def _digest(module: str) -> str | None:
    from saropt.code_digest import module_digest

    try:
        return module_digest(module, PACKAGE)
    except (ModuleNotFoundError, OSError, SyntaxError):
        return None


def install() -> bool:
    """Put :class:`LibraryCacheLocator` first among numba's cache locators when
    :data:`CACHE_ENV` is set; returns whether it is installed. Must run before the kernels'
    modules are imported (numba picks a kernel's locator when it decorates it)."""
    root = os.environ.get(CACHE_ENV)
    if not root:
        return False
    try:
        from numba.core import caching

        base = caching._CacheLocator
        # the class holding the locator list: CacheImpl since numba 0.61, _CacheImpl before
        impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
        impl._locator_classes  # noqa: B018  (numba internals: checked, not assumed)
    except (ImportError, AttributeError) as exc:  # another numba: its own cache, said once
        log.warning("%s ignored: this numba has no cache-locator hook (%s)", CACHE_ENV, exc)
        return False
    locator = _locator_class(base)
    if not any(getattr(c, "_saropt", False) for c in impl._locator_classes):
        impl._locator_classes.insert(0, locator)
    return True


@lru_cache(maxsize=None)
def _locator_class(base):
    class LibraryCacheLocator(base):
        """A saropt kernel's cache folder: ``{CACHE_ENV}/{module}-{digest}``."""

        _saropt = True

        def __init__(self, py_func, py_file, folder: Path, digest: str):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = str(folder)
            self._digest = digest

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return self._digest

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            module = getattr(py_func, "__module__", "") or ""
            root = os.environ.get(CACHE_ENV)
            if not root or not module.startswith(PACKAGE + ".") or not os.path.exists(py_file):
                return None  # numba's next locator
            digest = _digest(module)
            if digest is None:
                return None
            self = cls(py_func, py_file, Path(root) / f"{module}-{digest}", digest)
            try:
                self.ensure_cache_path()
            except OSError:
                return None
            return self

    return LibraryCacheLocator


#: a kernel folder not written for this long is removed by :func:`prune` [days]
PRUNE_AFTER_DAYS = 14


def prune(root: str | os.PathLike, max_age_days: float = PRUNE_AFTER_DAYS) -> int:
    """Remove the kernel folders under ``root`` not written for ``max_age_days`` (old code
    versions; a folder still in use is compiled again once); returns how many went."""
    import shutil
    import time

    root = Path(root)
    if not root.is_dir():
        return 0
    limit = time.time() - max_age_days * 86400.0
    gone = 0
    for folder in root.iterdir():
        try:
            if folder.is_dir() and folder.name.startswith(PACKAGE + ".") \
                    and folder.stat().st_mtime < limit:
                shutil.rmtree(folder, ignore_errors=True)
                gone += 1
        except OSError:
            continue
    return gone
