"""Per-pixel confidence of a semi-global match, read off the summed cost curve S(p, .).

Wrong heights on SAR-optical pairs are smooth and shared between costs (docs/studies/
matching-error-budget.md), so a useful measure must read the cost curve, not the height
map. Three measures, each computed for the winner k* of S (Hu and Mordohai, TPAMI 2012,
name the first two; the third is CNES Pandora's):

- ``pkrn``, the peak ratio without the winner's neighbourhood: (c2 - c1) / c1 with c1 =
  S(k*) and c2 = min S(k) over |k - k*| > 1 [-]; 0 = a second hypothesis as good as the
  winner, large = a unique minimum (c1 is bounded below by 1 cost unit).
- ``ambiguity``, Pandora's integral of the number of hypotheses within eta of the minimum,
  Amb(eta) = #{k : Sn(k) < eta} on the curve normalised to [0, 1] per pixel (Sn = (S - min)
  / (max - min)), averaged over eta in (0, eta_max] and divided by the hypotheses D [-];
  the integral has the closed form (1 / D) sum_k max(0, 1 - Sn(k) / eta_max). 1 / D = one
  sharp minimum, 1 = a flat curve.
- ``lr_distance``, the left-right distance: |height of p - height the other view's winner
  gave the pixel p lands on| in hypothesis steps (:func:`saropt.matching.epipolar_kernels.
  consistent_heights`); NaN where no other-view height exists.

The combined score is ``confidence = pkrn / (pkrn + PKRN_HALF) * (1 - w_a * ambiguity) *
(1 - w_lr * min(1, lr_distance / (2 * lr_threshold)))`` in [0, 1]: each factor is monotonic
in its measure and 1 for a perfect one. On the parameter area (docs/studies/
matching-error-budget.md) the ambiguity and the left-right distance, multiplied in with
weight 1, ranked worse than the pkrn alone (area under the error-vs-kept curve 0.783
against 0.765 at the shipped filter): the shipped weights are :data:`AMBIGUITY_WEIGHT` =
:data:`LR_WEIGHT` = 0, the score is the pkrn's factor, and the two measures are written for
study. ``reference`` versions in plain numpy are kept for tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

#: eta_max of the ambiguity integral, on the per-pixel normalised curve [-] (chosen on the
#: parameter area: docs/studies/matching-error-budget.md)
AMBIGUITY_ETA_MAX = 0.2
#: pkrn at which its factor of the combined score is 1/2 [-]
PKRN_HALF = 0.05
#: hypotheses either side of the winner excluded from the pkrn's second minimum [-]
PKRN_EXCLUDE = 1
#: weight of the ambiguity in the combined score [-] (0: measured to rank worse, above)
AMBIGUITY_WEIGHT = 0.0
#: weight of the left-right distance in the combined score [-] (0: as above)
LR_WEIGHT = 0.0


@dataclass
class Confidence:
    """The confidence maps of one match, all (H, W) float32 in reference geometry, NaN
    where the pixel has no height."""

    pkrn: np.ndarray
    ambiguity: np.ndarray
    lr_distance: np.ndarray
    score: np.ndarray

    def masked(self, valid: np.ndarray) -> "Confidence":
        """The maps with NaN outside ``valid``."""
        return Confidence(*(np.where(valid, a, np.nan).astype(np.float32)
                            for a in (self.pkrn, self.ambiguity, self.lr_distance, self.score)))


def curve_measures(total: np.ndarray, idx: np.ndarray,
                   eta_max: float = AMBIGUITY_ETA_MAX) -> tuple[np.ndarray, np.ndarray]:
    """(pkrn, ambiguity), each (H, W) float32, of the summed cost ``total`` (H, W, D) at the
    winners ``idx`` (H, W) int (see the module docstring). Rows in parallel."""
    if not eta_max > 0:
        raise ValueError(f"eta_max must be positive, got {eta_max}")
    h, w, _ = total.shape
    pkrn = np.empty((h, w), np.float32)
    amb = np.empty((h, w), np.float32)
    run_chunks(_curve_rows, h, total, idx.astype(np.int32, copy=False), float(eta_max), pkrn, amb)
    return pkrn, amb


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _curve_rows(total, idx, eta_max, pkrn, amb, r0, r1):
    h, w, nd = total.shape
    for r in range(r0, r1):
        for c in range(w):
            k0 = idx[r, c]
            lo = np.int32(total[r, c, 0])
            hi = lo
            c2 = np.int32(1 << 30)
            for k in range(nd):
                v = np.int32(total[r, c, k])
                lo = min(lo, v)
                hi = max(hi, v)
                if abs(k - k0) > PKRN_EXCLUDE and v < c2:
                    c2 = v
            c1 = np.int32(total[r, c, k0])
            if c2 == np.int32(1 << 30):
                pkrn[r, c] = 0.0
            else:
                pkrn[r, c] = (c2 - c1) / max(np.float32(c1), np.float32(1.0))
            span = np.float32(hi - lo)
            if span <= 0:
                amb[r, c] = 1.0
                continue
            s = np.float32(0.0)
            for k in range(nd):
                v = (np.float32(total[r, c, k]) - lo) / span
                if v < eta_max:
                    s += 1.0 - v / eta_max
            amb[r, c] = s / nd


def combined_score(pkrn: np.ndarray, ambiguity: np.ndarray, lr_distance: np.ndarray,
                   lr_threshold: float, *, ambiguity_weight: float = AMBIGUITY_WEIGHT,
                   lr_weight: float = LR_WEIGHT) -> np.ndarray:
    """The combined confidence in [0, 1] (module docstring). A NaN left-right distance
    (no other-view height: such pixels fail the check anyway) counts as the largest."""
    p = np.maximum(np.asarray(pkrn, np.float32), 0.0)
    a = np.clip(np.asarray(ambiguity, np.float32), 0.0, 1.0)
    lr = np.asarray(lr_distance, np.float32)
    lr_n = np.where(np.isnan(lr), 1.0,
                    np.clip(lr / (2.0 * max(float(lr_threshold), 1e-6)), 0.0, 1.0))
    score = p / (p + PKRN_HALF) * (1.0 - ambiguity_weight * a) * (1.0 - lr_weight * lr_n)
    return score.astype(np.float32)


def curve_measures_reference(total, idx, eta_max: float = AMBIGUITY_ETA_MAX):
    """Plain numpy :func:`curve_measures` for tests."""
    t = np.asarray(total, np.float64)
    h, w, nd = t.shape
    k = np.arange(nd)[None, None, :]
    i = np.asarray(idx)[..., None]
    c1 = np.take_along_axis(t, i, 2)[..., 0]
    far = np.abs(k - i) > PKRN_EXCLUDE
    c2 = np.where(far, t, np.inf).min(2)
    pkrn = np.where(np.isfinite(c2), (c2 - c1) / np.maximum(c1, 1.0), 0.0)
    lo, hi = t.min(2, keepdims=True), t.max(2, keepdims=True)
    span = hi - lo
    sn = np.where(span > 0, (t - lo) / np.where(span > 0, span, 1.0), 0.0)
    amb = np.maximum(0.0, 1.0 - sn / eta_max).sum(2) / nd
    amb = np.where(span[..., 0] > 0, amb, 1.0)
    return pkrn.astype(np.float32), amb.astype(np.float32)
