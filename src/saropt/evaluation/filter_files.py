"""SRTM-based outlier removal from files to files (paper 3.5): the entry point of rule
filter_srtm, which drops the points more than ``srtm_threshold_m`` from SRTM.

Both heights are ellipsoidal: :func:`saropt.io.dem.read_dem` converts SRTM's EGM96 heights.
The cloud is streamed: a first pass over its chunks finds which points are kept
(one bit per point is held) and the exact bounds of the kept ones, which fix the LAZ
header's offsets; a second pass writes the kept points chunk by chunk
(:func:`saropt.io.las.open_point_writer`). The file is byte for byte what the one-shot
``write_points`` of the kept points wrote (measured on munich and munich_4x).
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.streaming import sizes
from saropt.evaluation.api import srtm_filter_mask
from saropt.geodesy import transform_xy
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import extra_dimensions, open_point_writer, read_point_chunks

log = logging.getLogger(__name__)

CHUNK_POINTS = sizes.FILTER_CHUNK_POINTS  # saropt.streaming.sizes


def filter_srtm_files(inputs: dict, outputs: dict, *, threshold_m: float,
                      chunk_points: int = CHUNK_POINTS) -> dict:
    """Write the points of a cloud within ``threshold_m`` of SRTM; returns the counts.

    Parameters
    ----------
    inputs : paths ``points`` (LAS / LAZ with a CRS, heights above the WGS84 ellipsoid,
        extra dimensions kept) and ``srtm`` (the DEM, read by :func:`saropt.io.dem.read_dem`).
    outputs : path ``filtered``: the kept points, same CRS and extra dimensions, in file
        order.
    threshold_m : the largest |point height - SRTM height| kept [m]
        (:func:`saropt.evaluation.api.srtm_filter_mask`; points over SRTM voids are dropped).
    chunk_points : points read per chunk; bounds the memory, not the result.

    Returns
    -------
    dict
        ``{"points": points read, "kept": points written}``.

    Raises
    ------
    saropt.errors.InputError
        When ``threshold_m`` is not > 0, or the cloud is missing or has no CRS.
    """
    path = inputs["points"]
    dem = read_dem(inputs["srtm"])
    crs, count, chunks = read_point_chunks(path, chunk_points=chunk_points, with_extra=True)
    masks, lo, hi, types = [], None, None, {}
    for xyz, extra in chunks:  # pass 1: which points stay, and their bounds
        lon, lat = transform_xy(xyz[:, 0], xyz[:, 1], crs, 4326)
        keep = srtm_filter_mask(xyz[:, 2], sample_dem(dem, lon, lat), threshold_m)
        masks.append(np.packbits(keep))
        types = {k: v.dtype for k, v in extra_dimensions(extra).items()}
        if keep.any():
            k_lo, k_hi = xyz[keep].min(axis=0), xyz[keep].max(axis=0)
            lo = k_lo if lo is None else np.minimum(lo, k_lo)
            hi = k_hi if hi is None else np.maximum(hi, k_hi)
    _, _, chunks = read_point_chunks(path, chunk_points=chunk_points, with_extra=True)
    with open_point_writer(outputs["filtered"], mins=lo, maxs=hi, crs=crs, extra_types=types) as out:
        for (xyz, extra), bits in zip(chunks, masks):  # pass 2: the kept points
            keep = np.unpackbits(bits, count=len(xyz)).astype(bool)
            out.write(xyz[keep], {k: v[keep] for k, v in extra_dimensions(extra).items()})
    log.info("kept %d of %d points within %.1f m of SRTM", out.count, count, threshold_m)
    return {"points": int(count), "kept": int(out.count)}
