"""Named exceptions of saropt.

Every error that comes from bad input names what was bad (the file, the field or the
value) and what was expected, so a user can fix the input without reading the code.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class SaroptError(Exception):
    """Base class of all saropt errors."""


class InputError(SaroptError, ValueError):
    """A file or value that does not meet its contract.

    Parameters
    ----------
    message : what is wrong and what was expected.
    path : the file it came from, if any.
    field : the field, element path or key at fault, if any.
    """

    def __init__(self, message: str, *, path: Any = None, field: str | None = None):
        self.reason = message
        self.path = None if path is None else str(path)
        self.field = field
        where = []
        if self.path is not None:
            where.append(f"{self.path}")
        if field is not None:
            where.append(f"field {field!r}")
        prefix = (": ".join(where) + ": ") if where else ""
        super().__init__(prefix + message)


class RPCFormatError(InputError):
    """An RPC file or dictionary that is missing, malformed or incomplete."""


class ProductFormatError(InputError):
    """A SAR or optical product annotation that is missing or malformed."""


class ConfigError(InputError):
    """A configuration or study-area file that does not validate."""


class TiePointError(InputError):
    """Too few reliable tie points to adjust the optical RPC: ``found`` and ``needed``."""

    def __init__(self, message: str, *, found: int, needed: int, path: Any = None,
                 field: str | None = None):
        self.found, self.needed = int(found), int(needed)
        super().__init__(message, path=path, field=field)


class OutputError(SaroptError, OSError):
    """A result file that could not be written (full disk, lost folder...): names the file
    and the cause; nothing half-written is left under the name."""

    def __init__(self, message: str, *, path: Any = None):
        self.reason = message
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path is not None else message)


class OutsideValidityError(SaroptError, ValueError):
    """Points asked outside a model's validity domain (RPC box, orbit interval...).

    Attributes
    ----------
    indices : flat indices of the offending points.
    """

    def __init__(self, message: str, indices: np.ndarray | None = None):
        self.indices = np.asarray([] if indices is None else indices)
        super().__init__(message)


class ConvergenceError(SaroptError, RuntimeError):
    """An iterative solver that did not converge for some points.

    Attributes
    ----------
    indices : flat indices (into the broadcast input) of the points that failed.
    """

    def __init__(self, message: str, indices: np.ndarray | None = None):
        self.indices = np.asarray([] if indices is None else indices)
        super().__init__(message)


class LocalizationError(ConvergenceError):
    """RPC or sensor localization (image -> ground) did not converge for some points."""
