"""numba's on-disk cache keyed on everything a kernel depends on, shareable between checkouts.

numba's own cache (``cache=True``) checks only the source file of the cached function: a
kernel that calls a kernel of another module, or reads a constant from one, is loaded stale
from the cache after that other module changes (numba's documented limitation). In a fresh
clone that cannot happen (nothing is cached yet), which is also why a fresh clone, as CI
checks out, compiles every kernel again: the cache lives in the clone's ``__pycache__``, or
under ``NUMBA_CACHE_DIR`` in a folder named after the clone's absolute path.

With the environment variable :data:`CACHE_ENV` naming a folder, ``import saropt`` names
:class:`LibraryCacheLocator` to numba (its ``NUMBA_CACHE_LOCATOR_CLASSES`` setting, read when
numba is imported; :func:`install` where numba was imported first) for the kernels of
saropt: a kernel of module ``m`` is cached in ``{folder}/{m}-{digest}``,
``digest`` covering ``m`` and every saropt module it imports, directly or not
(:func:`saropt.code_digest.module_digest`). So a change to any of them compiles the kernel
again, an unchanged kernel loads from the cache in any checkout (two clones of one commit
share it), and two versions of the code never share a file. Without the variable nothing
changes (numba's own locators). The tests set it by default (``tests/conftest.py``); a user
may.
"""

from __future__ import annotations

import logging
import os
from functools import lru_cache
from pathlib import Path

from numba.core import caching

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


def _locator_list() -> list:
    """numba's list of cache locator classes (held by CacheImpl since numba 0.61, by
    _CacheImpl before)."""
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
    return impl._locator_classes


def _numba_locators() -> list:
    """numba's own cache locators, in its order."""
    return [c for c in _locator_list() if c is not LibraryCacheLocator]


class LibraryCacheLocator(caching._CacheLocator):
    """A saropt kernel's cache folder: ``{SAROPT_NUMBA_CACHE_DIR}/{module}-{digest}``; any
    other function gets the locator numba would give it.

    numba takes it from its ``NUMBA_CACHE_LOCATOR_CLASSES`` setting (set by ``import
    saropt`` before numba is imported) or from its locator list (:func:`install`)."""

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
        digest = _digest(module) if root and module.startswith(PACKAGE + ".") \
            and os.path.exists(py_file) else None
        if digest is not None:
            self = cls(py_func, py_file, Path(root) / f"{module}-{digest}", digest)
            try:
                self.ensure_cache_path()
                return self
            except OSError:
                pass
        for other in _numba_locators():  # not ours: numba's own choice
            locator = other.from_function(py_func, py_file)
            if locator is not None:
                return locator
        return None


def install() -> bool:
    """Put :class:`LibraryCacheLocator` first among numba's cache locators (for a numba
    imported before saropt); returns whether it is there. Kernels decorated before this
    keep numba's own locator."""
    if not os.environ.get(CACHE_ENV):
        return False
    locators = _locator_list()
    if LibraryCacheLocator not in locators:
        locators.insert(0, LibraryCacheLocator)
    return True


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
