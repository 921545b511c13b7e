"""The truth in SAR geometry from the whole DSM in memory: the test oracle of
:func:`saropt.scene.truth_blocks.optical_in_sar_blocks`, which production runs (the DSM read
block by block, :mod:`saropt.scene.truth_files`) and which gives the same arrays bit for bit
(tests/scene/test_strips.py)."""

from __future__ import annotations

import numpy as np

from saropt.scene.raycast import local_max_map, march_direction
from saropt.scene.truth_blocks import coregister_block
from saropt.scene.truth_geometry import truth_maps

__all__ = ["optical_in_sar"]


def optical_in_sar(dsm, grid, sar_model, optical_model, optical, sar_to_sensor_enu,
                   opt_to_sensor_enu):
    """Optical image in SAR geometry, mask of what both see, truth height per SAR pixel.

    The whole DSM in memory; :func:`saropt.scene.truth_blocks.optical_in_sar_blocks` gives the same arrays bit for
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
