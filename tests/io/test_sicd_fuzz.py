"""The SICD reader fuzzed (issue 30, as the TerraSAR-X and Sentinel-1 readers were): every
element of a written SICD XML removed in turn, the file truncated and bytes flipped; each
read either succeeds or stops with a saropt error naming the file (never a raw exception)."""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from saropt.errors import ProductFormatError, SaroptError
from saropt.io.sicd import read_sicd
from saropt.sensors.sar_synthetic import synthetic_model
from tests.io.conftest import TYPED_LEAVES

pytest.importorskip("sarpy")

#: truncation points and byte flips tried [-]
TRUNCATIONS = 12
FLIPS = 24


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    from tools.sicd_writer import write_sicd

    d = tmp_path_factory.mktemp("sicd")
    model = synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=30.0, rows=40, cols=30,
                            line_interval=1.5e-4, range_pixel_spacing_m=0.6,
                            wavelength_m=0.031, ascending=False)
    write_sicd(d / "s.xml", model, np.ones(model.shape, np.float32), scp_height_m=520.0,
               xml=True)
    return d


def _read(d, text: str, name: str) -> None:
    (d / f"{name}.xml").write_text(text)
    shutil.copy(d / "s.tif", d / f"{name}.tif")
    try:
        read_sicd(d / f"{name}.xml")
    except SaroptError as exc:
        assert f"{name}.xml" in str(exc), str(exc)


def test_every_element_removed_in_turn(written):
    text = (written / "s.xml").read_text()
    root = ET.fromstring(text)
    ET.register_namespace("", root.tag.split("}")[0].strip("{"))
    n = sum(1 for _ in root.iter()) - 1
    for i in range(n):
        r = ET.fromstring(text)
        parent = {c: p for p in r.iter() for c in p}
        target = [e for e in r.iter() if e is not r][i]
        parent[target].remove(target)
        _read(written, ET.tostring(r, encoding="unicode"), f"removed_{i}")


# the SCP's LLH.HAE alone is derived again by sarpy from its ECF (that read succeeds)
@pytest.mark.parametrize("path", [p for p in TYPED_LEAVES if not p.endswith(".HAE")])
def test_a_removed_component_is_named(written, path):
    text = (written / "s.xml").read_text()
    root = ET.fromstring(text)
    ns = root.tag.split("}")[0] + "}"
    ET.register_namespace("", ns.strip("{}"))
    *parents, leaf = path.split(".")
    parent = root.find("/".join(ns + p for p in parents))
    parent.remove(parent.find(ns + leaf))
    (written / "c.xml").write_text(ET.tostring(root, encoding="unicode"))
    shutil.copy(written / "s.tif", written / "c.tif")
    # sarpy drops the whole block (XYZ / LLH) when a component is missing, and derives the
    # SCP's ECF and LLH from each other: the error names the block's first absent element
    block = "GeoData.SCP" if path.startswith("GeoData.SCP") else path.rsplit(".", 1)[0]
    with pytest.raises(ProductFormatError, match=re.escape(block)) as err:
        read_sicd(written / "c.xml")
    assert err.value.field.startswith(block) and "absent" in str(err.value)


def test_truncated_and_flipped(written):
    text = (written / "s.xml").read_text()
    rng = np.random.default_rng(0)
    for k, cut in enumerate(np.linspace(0, len(text), TRUNCATIONS, endpoint=False).astype(int)):
        _read(written, text[:cut], f"cut_{k}")
    for k in range(FLIPS):
        chars = list(text)
        i = int(rng.integers(len(chars)))
        chars[i] = chr(rng.integers(33, 127))
        _read(written, "".join(chars), f"flip_{k}")
