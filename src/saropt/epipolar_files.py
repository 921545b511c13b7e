"""The epipolar analysis from files to files (paper 2.2, 3.3; Figs 9-14, 16): the entry point
of rule analyse_epipolar.

For a 3 x 3 grid of SAR pixels (the centre one is the "distinct point" of the figures),
:func:`analyse_epipolar_files` traces the epipolar curve in the optical image over the
area's mean height + [``height_min_m``, ``height_max_m``] in ``height_step_m`` steps (paper:
0-1200 m, 10 m) and reports: linear and quadratic fits and their residuals; conjugacy (two
points of the optical curve traced back into the SAR: cross-axis and slope differences of
the two SAR curves); Eq. 32 fitted to the SAR curve of an optical pixel (through the
rigorous SAR model when the annotation is given, else the SAR RPC); the curves before and
after the block adjustment (Fig 16). RPCs are evaluated beyond their validity box where the
height range asks for it (``extrapolate``).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from saropt.epipolar import EpipolarCurve, conjugacy, fit_curve, fit_eq32, trace_epipolar_curve
from saropt.io.atomic import write_json, write_text
from saropt.io.raster import read_raster
from saropt.io.terrasarx import read_tsx_annotation
from saropt.plots import epipolar as plots
from saropt.io.rpc_readers import read_rpc
from saropt.io.tables import rows_csv as table_csv
from saropt.errors import InputError

log = logging.getLogger(__name__)

#: the analysed SAR pixels: this fraction of the image in from each edge, 3 x 3
GRID_FRACTIONS = (0.25, 0.5, 0.75)


def analyse_epipolar_files(inputs: dict, outputs: dict, *, cfg: dict,
                           area: dict | None = None) -> dict:
    """Analyse the SAR-optical epipolar curves from files; returns the summary figures.

    Parameters
    ----------
    inputs : paths ``sar_rpc`` (RPC JSON), ``optical`` (GeoTIFF with its RPC),
        ``optical_adjusted_rpc`` (RPC JSON after the block adjustment); optional ``sar``
        (the SAR image, background of Figs 9 and 12; its shape when the RPC has none) and
        ``sar_annotation`` (TerraSAR-X XML: Eq. 32 through the rigorous model).
    outputs : paths ``table`` (CSV: analysis, sar_row, sar_col, quantity, value),
        ``summary`` (``{"epipolar": {...}}``) and ``figures`` (a folder, created: Figs 9-14
        and 16 as PNG).
    cfg : the ``epipolar`` config: ``height_min_m``, ``height_max_m``, ``height_step_m``
        [m, relative to the mean height].
    area : the area config: ``mean_height_m`` (else the middle of the SAR RPC's height
        range) and ``name`` (figure titles).

    Returns
    -------
    dict
        The summary written under ``epipolar``: residuals [optical px], conjugacy and
        slope differences, Eq. 32 residuals [SAR px], the curve length [optical px].
    """
    sar = read_rpc(inputs["sar_rpc"])
    opt_img, opt_meta = read_raster(inputs["optical"])
    opt = opt_meta["rpc"]
    adjusted = read_rpc(inputs["optical_adjusted_rpc"])
    sar_img = read_raster(inputs["sar"])[0] if inputs.get("sar") else None
    shape = sar.shape or (sar_img.shape if sar_img is not None else None)
    # area is optional here (a library caller may have none): then the RPC's mid height
    h0 = float((area or {}).get("mean_height_m", 0.5 * sum(sar.height_range)))
    heights = h0 + np.arange(float(cfg["height_min_m"]),
                             float(cfg["height_max_m"]) + 1e-9, float(cfg["height_step_m"]))
    if shape is None:
        raise InputError("the SAR RPC carries no image shape (IMAGE_SHAPE) and no SAR image "
                         "was given: the analysis grid needs the image size",
                         path=inputs["sar_rpc"], field="IMAGE_SHAPE")
    fr = np.array(GRID_FRACTIONS)
    rr, cc = np.meshgrid(fr * (shape[0] - 1), fr * (shape[1] - 1), indexing="ij")
    rr, cc = np.round(rr.ravel()), np.round(cc.ravel())
    before = trace_epipolar_curve(sar, opt, rr, cc, heights, extrapolate=True)
    after = trace_epipolar_curve(sar, adjusted, rr, cc, heights, extrapolate=True)
    rows = []
    lin_all, quad_all = [], []
    for k in range(rr.size):
        lin = fit_curve(before.row[k], before.col[k], 1)
        quad = fit_curve(before.row[k], before.col[k], 2)
        lin_all.append(lin)
        quad_all.append(quad)
        length = float(np.hypot(np.ptp(before.row[k]), np.ptp(before.col[k])))
        for name, val in (("linear_max_abs_px", lin.max_abs_px),
                          ("linear_min_px", float(lin.residual_px.min())),
                          ("linear_max_px", float(lin.residual_px.max())),
                          ("quadratic_max_abs_px", quad.max_abs_px), ("curve_length_px", length),
                          ("shift_after_px", float(np.mean(np.hypot(after.row[k] - before.row[k],
                                                                    after.col[k] - before.col[k]))))):
            rows.append({"analysis": "curve", "sar_row": rr[k], "sar_col": cc[k],
                         "quantity": name, "value": val})
    c = rr.size // 2  # the centre pixel: the distinct point of Figs 9-14
    # the numbers: two optical points at 1/4 and 3/4 of the full height range; the figure:
    # two points inside the optical image
    cj = conjugacy(sar, opt, rr[c], cc[c], heights, extrapolate=True)
    cj_fig = conjugacy(sar, opt, rr[c], cc[c], heights, pick_points(before, c, opt_img.shape),
                       extrapolate=True)
    eq32, eq32_model = eq32_fit(inputs.get("sar_annotation"), sar, opt, cj, heights)
    for name, val in (("conjugacy_max_px", cj.max_abs_diff_px),
                      ("slope_diff_max", cj.max_abs_slope_diff),
                      ("eq32_residual_max_px", eq32.max_abs_px),
                      ("eq32_normal_residual_max_px", eq32.max_abs_normal_px)):
        rows.append({"analysis": "conjugacy" if "eq32" not in name else f"eq32_{eq32_model}",
                     "sar_row": rr[c], "sar_col": cc[c], "quantity": name, "value": val})
    summary = {
        "heights_m": [float(heights[0]), float(heights[-1]), float(cfg["height_step_m"])],
        "points": int(rr.size),
        "linear_max_abs_px": max(f.max_abs_px for f in lin_all),
        "linear_min_px": min(float(f.residual_px.min()) for f in lin_all),
        "linear_max_px": max(float(f.residual_px.max()) for f in lin_all),
        "quadratic_max_abs_px": max(f.max_abs_px for f in quad_all),
        "conjugacy_max_px": cj.max_abs_diff_px, "conjugacy_axis": cj.cross_axis,
        "conjugacy_pick_heights_m": [float(x) for x in cj.pick_heights],
        "slope_diff_max": cj.max_abs_slope_diff,
        "eq32_residual_max_px": eq32.max_abs_px,
        "eq32_normal_residual_max_px": eq32.max_abs_normal_px, "eq32_model": eq32_model,
        "curve_length_px": float(np.hypot(np.ptp(before.row[c]), np.ptp(before.col[c]))),
    }
    write_text(outputs["table"], rows_csv(rows))
    figures(Path(outputs["figures"]), sar_img, opt_img, before, after, lin_all[c], quad_all[c],
            cj, cj_fig, (rr[c], cc[c]), c, (area or {}).get("name", ""))
    write_json(outputs["summary"], {"epipolar": summary})
    log.info("epipolar summary: %s", summary)
    return summary


def pick_points(curves, k, shape):
    """Heights of the two optical points traced back (Fig 12): the quartiles of the
    heights whose curve point lies in the optical image (of the whole range if none).

    Parameters
    ----------
    curves : :class:`saropt.epipolar.EpipolarCurve` of several SAR pixels (axis 0: pixel,
        axis 1: height).
    k : the SAR pixel (index on axis 0).
    shape : (rows, cols) of the optical image.

    Returns
    -------
    tuple of float
        Two heights [m]: the 1/4 and 3/4 quantiles (by index) of those inside the image,
        of all when fewer than 4 lie inside.
    """
    h = curves.heights
    inside = ((curves.row[k] >= 0) & (curves.row[k] <= shape[0] - 1) &
              (curves.col[k] >= 0) & (curves.col[k] <= shape[1] - 1))
    hin = h[inside] if inside.sum() >= 4 else h
    return tuple(float(hin[round(q * (hin.size - 1))]) for q in (0.25, 0.75))


def eq32_fit(annotation, sar_rpc, opt, cj, heights):
    """Eq. 32 on the SAR curve of the first back-traced optical point: rigorous or RPC.

    Parameters
    ----------
    annotation : path of the TerraSAR-X annotation, or None (then the SAR RPC's curve).
    sar_rpc : the SAR RPC; opt : the optical sensor model.
    cj : the conjugacy result of :func:`saropt.epipolar.conjugacy` (its ``back`` curves).
    heights : (n,) heights of the curve [m, ellipsoidal].

    Returns
    -------
    tuple
        (the Eq. 32 fit of :func:`saropt.epipolar.fit_eq32`, ``"rigorous"`` or ``"rpc"``).
    """
    if annotation:
        rigorous, _ = read_tsx_annotation(annotation)
        q = (cj.back.ref_row[0], cj.back.ref_col[0])
        curve = trace_epipolar_curve(opt, rigorous, *q, heights, extrapolate=True)
        r0 = rigorous.near_range_m / rigorous.range_pixel_spacing_m
        return fit_eq32(curve.row, curve.col, r0_px=r0), "rigorous"
    return fit_eq32(cj.back.row[0], cj.back.col[0]), "rpc"


def figures(folder, sar_img, opt_img, before, after, lin, quad, cj, cj_fig, sar_rc, c, name):
    """Write Figs 9-14 and 16 as PNG into ``folder`` (created).

    Parameters
    ----------
    folder : Path of the figure folder.
    sar_img, opt_img : the SAR image (or None) and the optical image, 2-D arrays.
    before, after : the epipolar curves of the SAR grid with the optical RPC before and
        after the adjustment.
    lin, quad : the linear and quadratic fits of the centre pixel's curve.
    cj, cj_fig : the conjugacy results of the numbers and of the figure.
    sar_rc : (row, col) of the centre SAR pixel; c : its index in the curves.
    name : the area name, in the titles.
    """
    folder.mkdir(parents=True, exist_ok=True)
    one = EpipolarCurve(before.heights, before.ref_row[c], before.ref_col[c], before.lon[c],
                        before.lat[c], before.row[c], before.col[c])
    plots.plot_curve_on_images(folder / "fig09_epipolar_curve.png", sar_img, opt_img, sar_rc,
                               one, f"{name}: epipolar curve of a SAR point")
    plots.plot_curve_vs_height(folder / "fig10_curve_vs_height.png", one, name)
    plots.plot_fit_residuals(folder / "fig11_fit_residuals.png", one.heights, lin, quad, name)
    plots.plot_conjugate_curves(folder / "fig12_conjugate_curves.png", sar_img, opt_img, cj_fig,
                                sar_rc, f"{name}: conjugate curves")
    plots.plot_conjugacy_difference(folder / "fig13_cross_difference.png", cj, slope=False,
                                    title=f"{name}: difference of the two SAR curves")
    plots.plot_conjugacy_difference(folder / "fig14_slope_difference.png", cj, slope=True,
                                    title=f"{name}: slope difference of the two SAR curves")
    plots.plot_before_after(folder / "fig16_before_after_adjustment.png", opt_img, before,
                            after, name)


def rows_csv(rows) -> str:
    """The analysis table as CSV text: the first row's keys as header, floats as ``%.6g``."""
    return table_csv(rows, ".6g")
