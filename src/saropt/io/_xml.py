"""Small helpers for reading SAR annotation XML with errors that name the element path.

Private to the SAR readers of :mod:`saropt.io` (``sentinel1``, ``terrasarx``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from saropt.errors import ProductFormatError


class XmlAnnotation:
    """An annotation file whose elements are fetched by slash paths from the root.

    Every getter raises :class:`ProductFormatError` naming the file and the full element
    path (``root/a/b``) when the element is missing, empty or not of the expected type.
    """

    def __init__(self, path, expected_root: str | None = None):
        self.path = Path(path)
        try:
            self.root = ET.parse(self.path).getroot()
        except FileNotFoundError:
            raise ProductFormatError("file not found", path=self.path) from None
        except ET.ParseError as exc:
            raise ProductFormatError(f"not well-formed XML ({exc})", path=self.path) from None
        if expected_root is not None and self.root.tag != expected_root:
            raise ProductFormatError(f"root element <{self.root.tag}>; expected "
                                     f"<{expected_root}>", path=self.path, field=self.root.tag)

    def full(self, rel: str, base: ET.Element | None = None, base_path: str | None = None):
        prefix = base_path if base is not None else self.root.tag
        return f"{prefix}/{rel}" if rel else prefix

    def element(self, rel: str, base=None, base_path=None) -> ET.Element:
        node = (self.root if base is None else base).find(rel)
        if node is None:
            raise ProductFormatError("element missing", path=self.path,
                                     field=self.full(rel, base, base_path))
        return node

    def elements(self, rel: str, base=None, base_path=None, *, min_count: int = 1):
        nodes = (self.root if base is None else base).findall(rel)
        if len(nodes) < min_count:
            raise ProductFormatError(f"{len(nodes)} elements; expected at least {min_count}",
                                     path=self.path, field=self.full(rel, base, base_path))
        return nodes

    def text(self, rel: str, base=None, base_path=None) -> str:
        node = self.element(rel, base, base_path)
        txt = (node.text or "").strip()
        if not txt:
            raise ProductFormatError("element empty", path=self.path,
                                     field=self.full(rel, base, base_path))
        return txt

    def float(self, rel: str, base=None, base_path=None) -> float:
        txt = self.text(rel, base, base_path)
        try:
            val = float(txt)
        except ValueError:
            raise ProductFormatError(f"{txt!r} is not a number", path=self.path,
                                     field=self.full(rel, base, base_path)) from None
        if not np.isfinite(val):
            raise ProductFormatError(f"{txt!r} is not finite", path=self.path,
                                     field=self.full(rel, base, base_path))
        return val

    def int(self, rel: str, base=None, base_path=None) -> int:
        txt = self.text(rel, base, base_path)
        try:
            return int(txt)
        except ValueError:
            raise ProductFormatError(f"{txt!r} is not an integer", path=self.path,
                                     field=self.full(rel, base, base_path)) from None

    def floats(self, rel: str, base=None, base_path=None) -> np.ndarray:
        txt = self.text(rel, base, base_path)
        try:
            return np.array([float(v) for v in txt.split()])
        except ValueError:
            raise ProductFormatError(f"{txt[:60]!r} is not a list of numbers", path=self.path,
                                     field=self.full(rel, base, base_path)) from None

    def time(self, rel: str, base=None, base_path=None) -> np.datetime64:
        txt = self.text(rel, base, base_path).rstrip("Z")
        try:
            return np.datetime64(txt, "ns")
        except ValueError:
            raise ProductFormatError(f"{txt!r} is not an ISO 8601 UTC time", path=self.path,
                                     field=self.full(rel, base, base_path)) from None
