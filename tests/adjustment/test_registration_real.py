"""The registration on six real Sentinel-1 / Sentinel-2 urban pairs (s1s2_volkov, read in
place; skipped when absent): a shift injected into the optical image is recovered within
0.5 px of the pair's own estimate without injection (the pairs carry their authors' 1-2 px
misregistration, so the test compares with and without, issue 27)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from saropt.adjustment.registration import RegistrationParams, align_images
from tests.conftest import SHARED_DATA

PAIRS = SHARED_DATA / "sar_optical" / "s1s2_volkov"
NAMES = ("048", "088", "176", "177", "271", "282")
#: the injected shift (row, col) [px] and the target of issue 27 [px]
INJECTED = (3.4, -2.7)
TOL_PX = 0.5


def _pair(name):
    if not (PAIRS / "sar" / f"{name}.png").exists():
        pytest.skip(f"real Sentinel-1 / -2 pairs not found under {PAIRS}")
    sar = cv2.imread(str(PAIRS / "sar" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
    opt = cv2.imread(str(PAIRS / "opt" / f"{name}.png"), cv2.IMREAD_COLOR)
    # 8-bit VH amplitude: 0 is a valid dark pixel here, +1 keeps ROEWA's ratio finite
    return sar.astype(np.float32) + 1.0, cv2.cvtColor(opt, cv2.COLOR_BGR2GRAY).astype(np.float32)


@pytest.mark.parametrize("name", NAMES)
def test_injected_shift_recovered_on_a_real_pair(name):
    sar, opt = _pair(name)
    p = RegistrationParams()
    ok = np.ones(sar.shape, bool)
    base, _ = align_images(sar, ok, opt, ok, p)
    # the content at optical pixel q moves to q + shift: the SAR pixel p is then at p + shift
    m = np.float32([[1, 0, INJECTED[1]], [0, 1, INJECTED[0]]])
    moved = cv2.warpAffine(opt, m, opt.shape[::-1], flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    got, reg = align_images(sar, ok, moved, np.isfinite(moved), p)
    assert reg.global_peak.ambiguity < p.max_ambiguity
    assert got.n_used >= 20
    assert got.shift_row_px - base.shift_row_px == pytest.approx(INJECTED[0], abs=TOL_PX)
    assert got.shift_col_px - base.shift_col_px == pytest.approx(INJECTED[1], abs=TOL_PX)
