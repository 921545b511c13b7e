"""The surfaces tie and check points take their heights from: the LiDAR (only the points near
the SAR rays that will be searched, one streamed pass) and SRTM, each with its height range
for the ray search; the area's mean height."""

from __future__ import annotations

import numpy as np

from saropt.adjustment.surface_heights import SURFACE_RADIUS_M, PointSurface, ray_footprint
from saropt.errors import InputError
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import read_points as read_las
from saropt.io.las_subset import read_points_near

#: margin added to a surface's height range for the ray search [m]
SURFACE_MARGIN_M = 5.0
#: LiDAR points kept within the surface's query radius plus this of the searched SAR rays [m]
#: (the rays' ground points are those of the search; this only covers rounding)
RAY_BUFFER_M = 1.0



def load_surfaces(lidar_path, srtm_path, sar=None, rows=None, cols=None, *, lidar_crs=None):
    """{'lidar': (surface, h_range), 'srtm': (surface, h_range)} for the inputs present.

    With the SAR model and the SAR pixels ``rows``, ``cols`` whose rays will be searched,
    the LiDAR surface holds only the points near those rays (one streamed pass, memory
    bounded by the number of pixels, not by the area) and answers their searches as the
    whole cloud does; without them, the whole cloud. ``lidar_crs``: the area's CRS of a
    LiDAR file that declares none (else the file's own is used).
    """
    out = {}
    if lidar_path and rows is None:
        xyz, crs, _ = read_las(lidar_path, crs=lidar_crs)
        s = PointSurface(xyz, crs)
        out["lidar"] = (s, (s.z_range[0] - SURFACE_MARGIN_M, s.z_range[1] + SURFACE_MARGIN_M))
    elif lidar_path:
        def rays(z_min, z_max):
            return ray_footprint(sar, rows, cols,
                                 (z_min - SURFACE_MARGIN_M, z_max + SURFACE_MARGIN_M))

        near = read_points_near(lidar_path, rays, SURFACE_RADIUS_M + RAY_BUFFER_M, crs=lidar_crs)
        s = PointSurface(near.xyz, near.crs, z_range=near.z_range)
        out["lidar"] = (s, (s.z_range[0] - SURFACE_MARGIN_M, s.z_range[1] + SURFACE_MARGIN_M))
    if srtm_path:
        dem = read_dem(srtm_path)
        z = dem.heights[np.isfinite(dem.heights)]
        out["srtm"] = (lambda lon, lat: sample_dem(dem, lon, lat),
                       (float(z.min()) - SURFACE_MARGIN_M, float(z.max()) + SURFACE_MARGIN_M))
    return out


def query_pixels(tie, chk, candidates, cfg):
    """SAR pixels whose rays the LiDAR surface is searched along: (rows, cols) [px].

    Check points always (LiDAR heights); tie points and the automatic candidates
    ((rows, cols) or None) when the height source is the LiDAR. ``cfg``: the validated
    ``adjustment`` config section.
    """
    rows, cols = [chk.sar[0]], [chk.sar[1]]
    if cfg["height_source"] == "lidar":
        rows.append(tie.sar[0])
        cols.append(tie.sar[1])
        if candidates is not None:
            rows.append(candidates[0])
            cols.append(candidates[1])
    return (np.concatenate([np.ravel(a).astype(float) for a in rows]),
            np.concatenate([np.ravel(a).astype(float) for a in cols]))


def mean_height(area: dict, surfaces: dict) -> float:
    """The area's mean height [m]: the area file's ``mean_height_m``, else the surface's."""
    # mean_height_m is an optional key of the area file (absent: from the surfaces)
    if area and area.get("mean_height_m") is not None:
        return float(area["mean_height_m"])
    for key in ("lidar", "srtm"):
        if key in surfaces:
            lo, hi = surfaces[key][1]
            return 0.5 * (lo + hi)
    raise InputError("no mean_height_m in the area file and no LiDAR / SRTM to derive it",
                     field="mean_height_m")
