""":func:`~saropt.scene.truth_reference.optical_in_sar` block by block: the truth DSM read a window
at a time, so that memory follows the block size, not the DSM's.

The SAR image is cut into square blocks of ``block_px`` pixels. For a block, the DSM cells
any of its rays can read are bounded: the range-Doppler loci of its pixels (the inverse
cubic at the scene's top and bottom, on the block's border and an interior grid) plus the
reach of the occlusion marches towards both sensors (:func:`~saropt.scene.raycast_window.
march_reach_cells`: a march stops once above the scene's top). That box, widened by the
local-maximum map's radius, is read, its local-maximum map made, and the kernels of
:mod:`~saropt.scene.raycast_window` run on it in the full grid's coordinates: every
arithmetic operation is the whole-DSM kernel's, so the outputs equal
:func:`~saropt.scene.truth_reference.optical_in_sar`'s bit for bit (tests/scene/test_strips.py).
The scene's height range (the marches' top, the loci's ends) is the whole DSM's, given by
the caller.
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit

from saropt.streaming import sizes
from saropt.scene.geometry import poly_eval
from saropt.scene.raycast import MARCH_STEP_CELLS
from saropt.scene.raycast_window import (
    ZMAX_MARGIN_CELLS,
    march_reach_cells,
    wbilinear,
    wfirst_hit,
    woccluded,
)
from saropt.scene.truth_geometry import VIS_EPS_M, truth_maps
from saropt.streaming.windows import blocks
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

log = logging.getLogger(__name__)

TRUTH_BLOCK_PX = sizes.TRUTH_BLOCK_PX  # saropt.streaming.sizes
#: cells added around the sampled loci box (the loci are nearly straight, the samples a
#: grid of INTERIOR_STEP_PX) [cells]
LOCI_PAD_CELLS = 3.0
#: spacing of the interior samples of a block's loci [px]
INTERIOR_STEP_PX = 32


@njit(cache=True)
def _exit_fraction_w(dsm, oi, oj, rows, cols, f0, it, jt, zt, ib, jb, zb, df):
    f = f0 + df
    while f < 1.0:
        i = it + f * (ib - it)
        j = jt + f * (jb - jt)
        if zt + f * (zb - zt) - wbilinear(dsm, oi, oj, rows, cols, i, j) > 0.0:
            return f
        f += df
    return 1.0


def coregister_block(dsm, zmax_map, oi, oj, grows, gcols, r0, c0, ic, ioff, isc, z_top, z_bot,
                      z_max, sar_dir, opt_dir, fc, foff, fsc, optical, out_opt, out_mask, out_h,
                      out_n):
    """The truth of the SAR pixels r0.., c0.. of the block outputs, on the DSM block
    dsm = full[oi:, oj:] of a (grows, gcols) grid: each pixel's locus is walked down through
    its surface crossings (layover: more than one, counted in out_n); the first one the SAR
    sees is its point (out_h), imaged in the optical image (out_opt) where that sees it too
    (out_mask). :func:`saropt.scene.truth_reference.optical_in_sar` runs it on the whole DSM at
    offset 0."""
    run_chunks(_coregister_rows, out_opt.shape[0], dsm, zmax_map, oi, oj, grows, gcols, r0, c0,
               ic, ioff, isc, z_top, z_bot, z_max, sar_dir, opt_dir, fc, foff, fsc, optical,
               out_opt, out_mask, out_h, out_n)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _coregister_rows(dsm, zmax_map, oi, oj, grows, gcols, r0, c0, ic, ioff, isc, z_top, z_bot,
                     z_max, sar_dir, opt_dir, fc, foff, fsc, optical, out_opt, out_mask, out_h,
                     out_n, rb_first, rb_end):
    """Rows rb_first..rb_end of the block outputs (each pixel on its own)."""
    for rb in range(rb_first, rb_end):
        _coregister_row(dsm, zmax_map, oi, oj, grows, gcols, rb, r0, c0, ic, ioff, isc, z_top,
                        z_bot, z_max, sar_dir, opt_dir, fc, foff, fsc, optical, out_opt,
                        out_mask, out_h, out_n)


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _coregister_row(dsm, zmax_map, oi, oj, grows, gcols, rb, r0, c0, ic, ioff, isc, z_top,
                    z_bot, z_max, sar_dir, opt_dir, fc, foff, fsc, optical, out_opt, out_mask,
                    out_h, out_n):
    """Row rb of the block outputs of :func:`coregister_block`."""
    cols = out_opt.shape[1]
    orows, ocols = optical.shape
    r = r0 + rb
    for cb in range(cols):
        c = c0 + cb
        it = poly_eval(ic[0], ioff, isc, r, c, z_top)
        jt = poly_eval(ic[1], ioff, isc, r, c, z_top)
        ib = poly_eval(ic[0], ioff, isc, r, c, z_bot)
        jb = poly_eval(ic[1], ioff, isc, r, c, z_bot)
        out_opt[rb, cb] = np.nan
        out_h[rb, cb] = np.nan
        out_mask[rb, cb] = 0
        out_n[rb, cb] = 0
        span = max(abs(ib - it), abs(jb - jt))
        df = MARCH_STEP_CELLS / max(span, 1.0)
        f0, found, zs, is_, js = 0.0, False, 0.0, 0.0, 0.0
        while f0 < 1.0:
            i0 = it + f0 * (ib - it)
            j0 = jt + f0 * (jb - jt)
            z0 = z_top + f0 * (z_bot - z_top)
            i, j, z, ok = wfirst_hit(dsm, zmax_map, oi, oj, grows, gcols, i0, j0, z0, ib, jb,
                                     z_bot)
            if not ok:
                break
            out_n[rb, cb] += 1
            if not found and not woccluded(dsm, zmax_map, oi, oj, grows, gcols, i, j,
                                           z + 0.05, sar_dir[0], sar_dir[1], sar_dir[2],
                                           z_max, VIS_EPS_M):
                found, zs, is_, js = True, z, i, j
            if z_top == z_bot:
                break
            fh = (z_top - z) / (z_top - z_bot)
            f0 = _exit_fraction_w(dsm, oi, oj, grows, gcols, fh, it, jt, z_top, ib, jb,
                                  z_bot, df)
        if not found:
            continue
        out_h[rb, cb] = zs
        orr = poly_eval(fc[0], foff, fsc, is_, js, zs)
        occ = poly_eval(fc[1], foff, fsc, is_, js, zs)
        if orr < 0.0 or occ < 0.0 or orr > orows - 1.0 or occ > ocols - 1.0:
            continue
        out_opt[rb, cb] = wbilinear(optical, 0, 0, orows, ocols, orr, occ)
        if woccluded(dsm, zmax_map, oi, oj, grows, gcols, is_, js, zs + 0.05, opt_dir[0],
                     opt_dir[1], opt_dir[2], z_max, VIS_EPS_M):
            continue
        out_mask[rb, cb] = 1


def _block_samples(r0: int, r1: int, c0: int, c1: int):
    """(row, col) samples of a block: its border pixels and an interior grid."""
    rr = np.arange(r0, r1, dtype=float)
    cc = np.arange(c0, c1, dtype=float)
    edge_r = np.concatenate([rr, rr, np.full(cc.size, r0), np.full(cc.size, r1 - 1)])
    edge_c = np.concatenate([np.full(rr.size, c0), np.full(rr.size, c1 - 1), cc, cc])
    gr, gc = np.meshgrid(rr[::INTERIOR_STEP_PX], cc[::INTERIOR_STEP_PX], indexing="ij")
    return np.concatenate([edge_r, gr.ravel()]), np.concatenate([edge_c, gc.ravel()])


def read_box(inv, block, h_range, reach_cells: float, grid_shape):
    """(i0, i1, j0, j1), half-open, of the DSM cells the rays of a SAR block can read,
    widened by the local-maximum map's radius and clipped to the grid."""
    r0, r1, c0, c1 = block
    rows, cols = grid_shape
    if not np.isfinite(reach_cells):
        return 0, rows, 0, cols
    rr, cc = _block_samples(r0, r1, c0, c1)
    ii, jj = inv(np.concatenate([rr, rr]), np.concatenate([cc, cc]),
                 np.repeat(np.asarray(h_range, float), rr.size))
    pad = reach_cells + LOCI_PAD_CELLS + 2.0 + ZMAX_MARGIN_CELLS
    i0 = max(int(np.floor(float(ii.min()) - pad)), 0)
    i1 = min(int(np.ceil(float(ii.max()) + pad)) + 1, rows)
    j0 = max(int(np.floor(float(jj.min()) - pad)), 0)
    j1 = min(int(np.ceil(float(jj.max()) + pad)) + 1, cols)
    return i0, max(i1, i0), j0, max(j1, j0)


def optical_in_sar_blocks(read_dsm, dsm_range, grid, sar_model, optical_model, optical,
                          sar_to_sensor_enu, opt_to_sensor_enu, *,
                          block_px: int = TRUTH_BLOCK_PX):
    """:func:`~saropt.scene.truth_reference.optical_in_sar` from a DSM read by windows.

    Parameters
    ----------
    read_dsm : callable (i0, i1, j0, j1) -> float32 (i1 - i0, j1 - j0) block of the truth
        DSM on ``grid`` (half-open rows and columns) [m ellipsoidal].
    dsm_range : (min, max) of the whole DSM [m] (its float32 values).
    grid, sar_model, optical_model, optical, sar_to_sensor_enu, opt_to_sensor_enu : as for
        :func:`~saropt.scene.truth_reference.optical_in_sar`.
    block_px : SAR pixels per block side.

    Returns
    -------
    The four arrays of :func:`~saropt.scene.truth_reference.optical_in_sar`, equal bit for bit.
    """
    from saropt.scene.raycast import local_max_map, march_direction

    rows, cols = sar_model.shape
    h_range = (float(dsm_range[0]) - 1.0, float(dsm_range[1]) + 1.0)
    inv, fwd = truth_maps(grid, sar_model, optical_model, h_range)
    sar_dir = np.array(march_direction(sar_to_sensor_enu, grid.posting_m))
    opt_dir = np.array(march_direction(opt_to_sensor_enu, grid.posting_m))
    span = h_range[1] - h_range[0]
    reach = max(march_reach_cells(sar_dir, span), march_reach_cells(opt_dir, span))
    out_opt = np.empty((rows, cols), np.float32)
    out_mask = np.empty((rows, cols), np.uint8)
    out_h = np.empty((rows, cols), np.float32)
    out_n = np.empty((rows, cols), np.uint8)
    opt = np.ascontiguousarray(optical, np.float32)
    step = max(int(block_px), 1)
    largest = 0
    for r0, r1, c0, c1 in blocks((rows, cols), step):
        i0, i1, j0, j1 = read_box(inv, (r0, r1, c0, c1), h_range, reach, grid.shape)
        d = np.ascontiguousarray(read_dsm(i0, i1, j0, j1), np.float32)
        largest = max(largest, d.size)
        parts = [np.empty((r1 - r0, c1 - c0), t)
                 for t in (np.float32, np.uint8, np.float32, np.uint8)]
        coregister_block(d, local_max_map(d), i0, j0, grid.shape[0], grid.shape[1], r0,
                          c0, inv.coeffs, inv.offset, inv.scale, h_range[1], h_range[0],
                          h_range[1], sar_dir, opt_dir, fwd.coeffs, fwd.offset, fwd.scale,
                          opt, *parts)
        for full, part in zip((out_opt, out_mask, out_h, out_n), parts):
            full[r0:r1, c0:c1] = part
    log.info("optical in SAR geometry by %d px blocks: largest DSM window %.1f Mcells "
             "(whole DSM %.1f Mcells), march reach %.0f cells", step, largest / 1e6,
             grid.shape[0] * grid.shape[1] / 1e6, reach)
    return out_opt, out_mask, out_h, out_n
