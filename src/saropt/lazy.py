"""PEP 562 lazy names of a package: ``package.<name>`` imports its module on first use, so
importing the package stays light (no numba, no matplotlib)."""

from __future__ import annotations

import importlib
from typing import Any, Callable


def lazy_api(package: str, api: dict[str, str], namespace: dict[str, Any]
             ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` whose public names ``api`` (name -> module)
    are imported on first use and kept in its ``namespace`` (its ``globals()``)."""
    def __getattr__(name: str) -> Any:
        if name in api:
            value = getattr(importlib.import_module(api[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(api))

    return __getattr__, __dir__
