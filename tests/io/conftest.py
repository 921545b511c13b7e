"""Builders shared by the io tests."""

from __future__ import annotations

from saropt.sensors.sicd_geometry import REQUIRED_ELEMENTS

#: required SICD elements that sarpy's typed blocks refuse to hold None (XYZ / LLH
#: components): absent only when read from a file (tests/io/test_sicd_fuzz.py), the others
#: are also tested on the structure (tests/io/test_sicd.py)
TYPED_LEAVES = tuple(p for p in REQUIRED_ELEMENTS
                     if p.rsplit(".", 1)[-1] in ("X", "Y", "Z", "HAE") and "ARPPoly" not in p)
