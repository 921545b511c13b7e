"""Check points of the block adjustment (paper 3.4, Table 4, Eq. 44): their heights and
the figures before and after the adjustment.

Heights: the LiDAR's (paper 3.4), the root of the SAR ray picked with the adjusted optical
model; without a LiDAR the CSV's ``height_m`` column where it has one, else the DEM's (a
real area without ``products.lidar``: :mod:`saropt.area_products`), the source named in the
summary. An area without check points gets Table 4 as one note row, "not measured".
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from saropt.adjustment.estimate import check_point_residuals, table4_rows
from saropt.adjustment.surface_heights import point_heights
from saropt.errors import InputError

log = logging.getLogger(__name__)

#: a check point's surface height must lie this close to the height where the SAR and the
#: adjusted optical rays intersect [m] (2 m: a gross-error bound, 5 px of SAR parallax;
#: the triangulation itself is good to a few decimetres)
CHECK_HEIGHT_TOL_M = 2.0
#: Table 4 and its summary entry for an area without check points
NOT_MEASURED_NOTE = "not measured (no check points)"


@dataclass(frozen=True)
class CheckFigures:
    """``summary``: the adjustment summary's check-point entries; ``table4``: the rows of
    table4_check_points.csv."""

    summary: dict
    table4: list[dict]


def check_point_figures(sar, opt, adjusted, chk, surfaces, h0, path) -> CheckFigures:
    """Table 4 of the check points ``chk`` (a :class:`~saropt.io.points.PointTable`, maybe
    of no point) before (``opt``) and after (``adjusted``) the adjustment.

    surfaces : {'lidar' / 'srtm': (surface, h_range)} present; h0 : the mean height [m];
    path : the check-point file (named in errors).

    Raises
    ------
    InputError : check points were given but none has a trustworthy height.
    """
    if len(chk) == 0:
        return CheckFigures({"check_points": 0, "check_points_without_height": 0,
                             "check_height_source": None, "check_rmse_before_m": None,
                             "check_rmse_after_m": None, "table4": NOT_MEASURED_NOTE},
                            [{"adjustment": NOT_MEASURED_NOTE}])
    if "lidar" in surfaces:
        source, given = "lidar", None
    elif "height_m" in chk.extra:
        source, given = "column", chk.extra["height_m"]
    else:
        source, given = "srtm", None
    surf, h_range = surfaces.get(source, (None, None)) if given is None else (None, None)
    if given is None and surf is None:
        raise InputError("check points need a height: no LiDAR, no DEM and no height_m column",
                         path=path, field="height_m")
    # a LiDAR root far from the (adjusted) SAR-optical intersection leaves the point out; a
    # DEM is no surface model (a roof corner lies metres above it), so its heights are
    # taken as they are: Table 4 then measures the DEM's height error too
    h_chk, h_src = point_heights(sar, adjusted, *chk.sar, *chk.opt, mean_height_m=h0,
                                 surface=surf, h_range=h_range,
                                 max_hint_diff_m=CHECK_HEIGHT_TOL_M if source == "lidar" else None,
                                 given=given)
    n_given = len(chk)
    bad = h_src == "unresolved"
    n_unresolved = int(np.sum(bad))
    if n_unresolved:
        log.warning("%d check point(s) without a trustworthy %s height left out: %s",
                    n_unresolved, source, list(chk.ids[bad]))
        chk, h_chk = chk.subset(~bad), h_chk[~bad]
    if len(chk) == 0:
        raise InputError(
            f"no check point with a {source} height: {n_given} point(s) in this file (the "
            f"preprocessed copy of the area's products.check_points, in the new images' "
            f"pixels), {n_unresolved} without a trustworthy {source} height within "
            f"{CHECK_HEIGHT_TOL_M} m of the SAR-optical intersection; expected at least one",
            path=path)
    if source != "lidar":
        log.info("check-point heights from %s (no LiDAR)", source)
    pixels = (chk.sar_row, chk.sar_col, chk.opt_row, chk.opt_col)
    before = check_point_residuals(sar, opt, *pixels, h_chk)
    after = check_point_residuals(sar, adjusted, *pixels, h_chk)
    return CheckFigures({"check_points": len(chk), "check_points_without_height": n_unresolved,
                         "check_height_source": source,
                         "check_rmse_before_m": before.stats()["rmse_m"],
                         "check_rmse_after_m": after.stats()["rmse_m"]},
                        table4_rows(before, after))
