"""The synthetic pair as a perfect matcher would see it, and how hard it is.

:func:`optical_in_sar` resamples the (preprocessed) optical image into the (preprocessed)
SAR geometry through the truth DSM: for every SAR pixel the range-Doppler locus (the
pixel's localization as the height runs from the top of the scene to its bottom; a straight
segment to within a centimetre over the scene's height span) is marched down through the
DSM, counting every crossing into the surface (more than one: layover, several scatterers
at the same range). The pixel's point is the highest crossing the SAR sees (one in radar
shadow is skipped for the next one down the locus); it is projected into the optical image
with the true (bias-corrected) optical model. A pixel counts as seen by both when that point
is also not hidden from the optical camera (both tested by a march towards each sensor).

:func:`pair_statistics` gives the global correlation and the mutual information (32 bins)
of the pair over that mask, the numbers the issue compares with real urban SAR-optical
pairs (0.09-0.25 and 0.05-0.16 bits).
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.scene.truth_geometry import truth_maps

log = logging.getLogger(__name__)

#: bins of the mutual information histogram (per image) [-]
MI_BINS = 32
#: percentiles clipping each image before binning [%]
MI_CLIP_PERCENT = (0.5, 99.5)
def optical_in_sar(dsm, grid, sar_model, optical_model, optical, sar_to_sensor_enu,
                   opt_to_sensor_enu):
    """Optical image in SAR geometry, mask of what both see, truth height per SAR pixel.

    The whole DSM in memory; :func:`optical_in_sar_blocks` gives the same arrays bit for
    bit from a DSM read block by block.

    Parameters
    ----------
    dsm : (rows, cols) truth DSM on ``grid`` [m ellipsoidal].
    sar_model : SensorModel of the SAR image (its ``shape`` is the output shape).
    optical_model : true SensorModel of the optical image (bias removed).
    optical : the optical image array.
    sar_to_sensor_enu, opt_to_sensor_enu : unit ENU vectors ground -> sensor.

    Returns
    -------
    optical_in_sar (float32, NaN where not imaged), mask (uint8), height (float32, NaN
    where no crossing is seen by the SAR), crossings (uint8: surface crossings of the
    pixel's locus; > 1 is layover).
    """
    from saropt.scene.raycast import local_max_map, march_direction
    from saropt.scene.truth_blocks import coregister_block

    rows, cols = sar_model.shape
    h_range = (float(np.nanmin(dsm)) - 1.0, float(np.nanmax(dsm)) + 1.0)
    inv, fwd = truth_maps(grid, sar_model, optical_model, h_range)
    out_opt = np.empty((rows, cols), np.float32)
    out_mask = np.empty((rows, cols), np.uint8)
    out_h = np.empty((rows, cols), np.float32)
    out_n = np.empty((rows, cols), np.uint8)
    d = np.ascontiguousarray(dsm, np.float32)
    # the block kernel on one block: the whole DSM at offset (0, 0), every SAR pixel
    coregister_block(d, local_max_map(d), 0, 0, d.shape[0], d.shape[1], 0, 0, inv.coeffs,
                      inv.offset, inv.scale, h_range[1], h_range[0], h_range[1],
                      np.array(march_direction(sar_to_sensor_enu, grid.posting_m)),
                      np.array(march_direction(opt_to_sensor_enu, grid.posting_m)),
                      fwd.coeffs, fwd.offset, fwd.scale, np.ascontiguousarray(optical, np.float32),
                      out_opt, out_mask, out_h, out_n)
    return out_opt, out_mask, out_h, out_n


def mutual_information_bits(a, b, bins: int = MI_BINS) -> float:
    """Mutual information [bits] of two samples, equal-width bins between the
    MI_CLIP_PERCENT percentiles of each."""
    a = np.asarray(a, float).ravel()
    b = np.asarray(b, float).ravel()
    la, ha = np.percentile(a, MI_CLIP_PERCENT)
    lb, hb = np.percentile(b, MI_CLIP_PERCENT)
    joint, _, _ = np.histogram2d(np.clip(a, la, ha), np.clip(b, lb, hb), bins=bins,
                                 range=[[la, ha + 1e-12], [lb, hb + 1e-12]])
    p = joint / joint.sum()
    pa = p.sum(1, keepdims=True)
    pb = p.sum(0, keepdims=True)
    nz = p > 0
    return float(np.sum(p[nz] * np.log2(p[nz] / (pa @ pb)[nz])))


def pair_statistics(sar, optical_in_sar_img, mask) -> dict:
    """Correlation and MI of SAR amplitude vs optical grey value over ``mask``."""
    m = (mask > 0) & np.isfinite(optical_in_sar_img) & np.isfinite(sar)
    # the selected pixels only in float64 (not whole-image float64 copies first)
    a = np.asarray(sar)[m].astype(float)
    b = np.asarray(optical_in_sar_img)[m].astype(float)
    if a.size < 100:
        return {"pixels": int(a.size), "correlation": None, "mutual_information_bits": None}
    return {"pixels": int(a.size), "correlation": float(np.corrcoef(a, b)[0, 1]),
            "mutual_information_bits": mutual_information_bits(a, b), "mi_bins": MI_BINS}
