"""Accuracy of a point cloud against a reference LiDAR cloud (paper 3.5, Tables 5 and 6).

The paper's metric (:mod:`saropt.evaluation.knn`): for each reconstructed point p, the plane
fitted (least squares) to its k = 6 nearest reference points; the perpendicular distance
d = (p - c) . n from p to that plane (c the neighbours' centroid, n the unit normal, oriented
upwards), and its split into X, Y and Z: d * n = (dx, dy, dz). Table 5 gives mean, STD and
RMSE of dx, dy, dz; Table 6 the 25 / 50 / 75 % quantiles and the mean of |d|, for

* the original cloud,
* the cloud after SRTM filtering: points farther than 5 m (vertically) from SRTM dropped,
  both in ellipsoidal heights (``saropt.io.dem`` converts SRTM's EGM96 heights),
* SRTM itself, sampled at the same (x, y) positions.

Also by CloudCompare's C2C definition (``original_cloudcompare``), for comparison with it.
:func:`accuracy_report` holds the whole reference in memory; its blockwise twin
:func:`saropt.evaluation.reference.blockwise_accuracy_report` gives the same bits with the LiDAR
on disk, and the workflow's :func:`saropt.evaluation.stream.streamed_accuracy_report` the same
again with no cloud held whole.
"""

from __future__ import annotations

import logging

import numpy as np
import pyproj

from saropt.errors import InputError
from saropt.evaluation.knn import (  # noqa: F401  (re-exported: the metric's public names)
    CHUNK_POINTS,
    DEFAULT_KNN,
    PlaneDistances,
    check_xyz,
    fit_planes,
    fit_planes_fast,
    build_reference_tree,
    knn_plane_distances,
    knn_plane_distances_loop,
    reference_origin,
)

log = logging.getLogger(__name__)

#: SRTM filter threshold (paper 3.5) [m]
DEFAULT_SRTM_THRESHOLD_M = 5.0
#: quantiles of |d| in Table 6 [-]
QUANTILES = (0.25, 0.50, 0.75)


def axis_statistics(components: np.ndarray) -> dict[str, dict[str, float]]:
    """Table 5: mean, STD and RMSE [m] of the X, Y and Z components of the distances."""
    c = np.asarray(components, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 3 or len(c) == 0:
        raise InputError(f"expected non-empty (N, 3) components, got shape {c.shape}",
                         field="components")
    out = {}
    for j, axis in enumerate("xyz"):
        v = c[:, j]
        out[axis] = {"mean": float(v.mean()), "std": float(v.std()),
                     "rmse": float(np.sqrt(np.mean(v * v)))}
    return out


def distance_quantiles(distance: np.ndarray) -> dict[str, float]:
    """Table 6: 25 / 50 / 75 % quantiles and mean of |d| [m], and the point count."""
    a = np.abs(np.asarray(distance, dtype=np.float64))
    a = a[np.isfinite(a)]
    if a.size == 0:
        raise InputError("no finite distance: nothing to summarise", field="distance")
    q = np.quantile(a, QUANTILES)
    return {"q25": float(q[0]), "q50": float(q[1]), "q75": float(q[2]),
            "mean": float(a.mean()), "points": int(a.size)}


def srtm_filter_mask(z: np.ndarray, z_srtm: np.ndarray,
                     threshold_m: float = DEFAULT_SRTM_THRESHOLD_M) -> np.ndarray:
    """Points kept by the SRTM filter (paper 3.5): |z - z_srtm| <= threshold [m].

    Both heights above the same datum (ellipsoidal in saropt). A point where SRTM is void
    (NaN) cannot be checked and is dropped.
    """
    if not threshold_m > 0:
        raise InputError(f"threshold must be > 0 m, got {threshold_m}", field="srtm_threshold_m")
    z = np.asarray(z, dtype=np.float64)
    zs = np.asarray(z_srtm, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(zs) & (np.abs(z - zs) <= threshold_m)


def reproject_points(xyz: np.ndarray, src_crs, dst_crs) -> np.ndarray:
    """Points from ``src_crs`` to ``dst_crs`` (horizontal reprojection; Z kept).

    Both CRSs must be projected with metre axes (``saropt.io.las.read_points`` converts
    feet). Z must already be in the same vertical datum; a compound source CRS whose
    vertical part is not ellipsoidal is refused rather than compared in the wrong frame.
    """
    src = pyproj.CRS.from_user_input(src_crs)
    dst = pyproj.CRS.from_user_input(dst_crs)
    for crs, name in ((src, "source"), (dst, "target")):
        if crs.is_compound:
            vert = crs.sub_crs_list[1]
            raise InputError(f"{name} CRS has the vertical datum {vert.name!r}; saropt compares "
                             "ellipsoidal heights: convert Z first", field="crs")
        if not crs.is_projected or any(ax.unit_conversion_factor != 1.0 for ax in crs.axis_info):
            raise InputError(f"{name} CRS {crs.name!r} is not projected in metres", field="crs")
    a = np.asarray(xyz, dtype=np.float64)
    if src.equals(dst):
        return a.copy()
    t = pyproj.Transformer.from_crs(src, dst, always_xy=True)
    x, y = t.transform(a[:, 0], a[:, 1])
    out = np.column_stack([x, y, a[:, 2]])
    if not np.all(np.isfinite(out)):
        raise InputError(f"reprojection {src.name!r} -> {dst.name!r} failed for some points",
                         field="crs")
    return out


def evaluate_cloud(points: np.ndarray, tree, *, k: int = DEFAULT_KNN,
                   workers: int = 1) -> tuple[dict, PlaneDistances]:
    """Tables 5 and 6 of one cloud against a reference tree: (figures dict, distances)."""
    pd = knn_plane_distances(points, tree=tree, k=k, workers=workers)
    return cloud_figures(pd.distance, pd.components), pd


def cloud_figures(distance: np.ndarray, components: np.ndarray) -> dict:
    """Table 6 (quantiles, mean, count) and, under ``axes``, Table 5 of one cloud's distances
    (N,) and their components (N, 3) [m]."""
    figures: dict = distance_quantiles(distance)
    figures["axes"] = axis_statistics(components)
    return figures


#: a point farther than this (horizontally) from every reference point lies outside the
#: LiDAR's coverage and is not evaluated [m]
DEFAULT_COVERAGE_GAP_M = 5.0
#: "good" points of Figs 20-21: within this distance of the reference [m]
DEFAULT_NEAR_THRESHOLD_M = 1.0


#: cells of the coverage grid per ``gap_m``: the coverage test is exact to gap_m / this
COVERAGE_CELLS_PER_GAP = 4


def inside_coverage(points: np.ndarray, reference: np.ndarray,
                    gap_m: float = DEFAULT_COVERAGE_GAP_M, workers: int = 1) -> np.ndarray:
    """(N,) bool: points whose nearest reference point is within ``gap_m`` horizontally.

    Measured on an occupancy grid of ``gap_m / COVERAGE_CELLS_PER_GAP`` cells (a Euclidean
    distance transform from the occupied cells), so the test is exact to within one cell
    diagonal; linear in the number of points, where a 2-D kd-tree over millions of LiDAR
    points took longer than the evaluation itself. ``workers`` is kept for the signature.
    """
    from scipy.ndimage import distance_transform_edt

    pts = np.asarray(points, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(0, bool)
    cell = float(gap_m) / COVERAGE_CELLS_PER_GAP
    pad = COVERAGE_CELLS_PER_GAP + 2
    lo = np.minimum(ref[:, :2].min(axis=0), pts[:, :2].min(axis=0)) - pad * cell
    hi = np.maximum(ref[:, :2].max(axis=0), pts[:, :2].max(axis=0)) + pad * cell
    shape = np.ceil((hi - lo) / cell).astype(int) + 1
    occupied = np.zeros(tuple(shape), bool)
    ij = ((ref[:, :2] - lo) / cell).astype(np.int64)
    occupied[ij[:, 0], ij[:, 1]] = True
    dist_cells = distance_transform_edt(~occupied)
    pij = ((pts[:, :2] - lo) / cell).astype(np.int64)
    return dist_cells[pij[:, 0], pij[:, 1]] * cell <= gap_m


def accuracy_report(
    points: np.ndarray,
    filtered: np.ndarray,
    reference: np.ndarray,
    srtm_z: np.ndarray,
    *,
    k: int = DEFAULT_KNN,
    near_threshold_m: float = DEFAULT_NEAR_THRESHOLD_M,
    coverage_gap_m: float = DEFAULT_COVERAGE_GAP_M,
    workers: int = 1,
) -> tuple[dict, dict[str, np.ndarray]]:
    """Tables 5 and 6 for the original cloud, the SRTM-filtered cloud and SRTM itself.

    Parameters
    ----------
    points : (N, 3) reconstructed points [m], same metric CRS and height datum as reference.
    filtered : (F, 3) the SRTM-filtered points.
    reference : (M, 3) LiDAR points.
    srtm_z : (N,) SRTM height at each of ``points``' (x, y) [m, same datum]; NaN = void.
    k, near_threshold_m, coverage_gap_m, workers : see the module constants.

    Returns
    -------
    report : dict with ``points`` (evaluated original points), ``outside_coverage``,
        ``original`` / ``filtered`` / ``srtm`` (q25, q50, q75, mean [m], points, axes),
        ``original_cloudcompare`` (the same figures by CloudCompare's C2C definition),
        ``rmse_xyz_m`` [x, y, z] and ``table5`` (per axis mean / std / rmse) of the original
        cloud, ``near_fraction`` (share within ``near_threshold_m``) and the parameters.
    arrays : ``distance``, ``components``, ``inside`` (original, over all N points, NaN
        outside coverage), ``filtered_distance``, ``srtm_distance`` for figures.
    """
    pts = check_xyz(points, "points")
    srtm_z = np.asarray(srtm_z, dtype=np.float64)
    if srtm_z.shape != (len(pts),):
        raise InputError(f"srtm_z must have shape ({len(pts)},), got {srtm_z.shape}",
                         field="srtm_z")
    tree = build_reference_tree(reference, k)
    inside = inside_coverage(pts, reference, coverage_gap_m, workers)
    check_coverage(inside, coverage_gap_m)
    pd = knn_plane_distances(pts[inside], tree=tree, k=k, workers=workers)
    # the same points by CloudCompare's C2C local-model definition, for comparison with it
    cc = knn_plane_distances(pts[inside], tree=tree, k=k, cloudcompare=True, workers=workers)
    filt_pts = check_xyz(filtered, "filtered")
    filt_in = filt_pts[inside_coverage(filt_pts, reference, coverage_gap_m, workers)]
    pdf = knn_plane_distances(filt_in, tree=tree, k=k, workers=workers)
    has_srtm = inside & np.isfinite(srtm_z)
    srtm_pts = srtm_points(pts, srtm_z, has_srtm)
    pds = knn_plane_distances(srtm_pts, tree=tree, k=k, workers=workers)
    return assemble_report(inside, (pd.distance, pd.components), cc.distance,
                           (pdf.distance, pdf.components), (pds.distance, pds.components), k=k,
                           near_threshold_m=near_threshold_m, coverage_gap_m=coverage_gap_m)


def check_coverage(inside: np.ndarray, coverage_gap_m: float) -> None:
    """Refuse a cloud of which no point lies within the reference's coverage."""
    if not inside.any():
        raise InputError(f"none of the {len(inside)} points lies within {coverage_gap_m} m of "
                         "the reference LiDAR: wrong CRS or no overlap?", field="points")


def srtm_points(points: np.ndarray, srtm_z: np.ndarray, has_srtm: np.ndarray) -> np.ndarray:
    """(S, 3) SRTM "cloud": the (x, y) of ``points[has_srtm]`` at their SRTM heights."""
    if not has_srtm.any():
        raise InputError("SRTM is void at every evaluated point", field="srtm")
    return np.column_stack([points[has_srtm, :2], srtm_z[has_srtm]])


def assemble_report(inside: np.ndarray, original: tuple[np.ndarray, np.ndarray],
                    cc_distance: np.ndarray, filtered: tuple[np.ndarray, np.ndarray],
                    srtm: tuple[np.ndarray, np.ndarray], *, k: int, near_threshold_m: float,
                    coverage_gap_m: float,
                    full: tuple[np.ndarray, np.ndarray] | None = None,
                    ) -> tuple[dict, dict[str, np.ndarray]]:
    """The (report, arrays) of :func:`accuracy_report` from its distances.

    ``inside`` (N,) marks the evaluated points; ``original`` is (distance (n,), components
    (n, 3)) [m] of ``points[inside]`` in that order, ``cc_distance`` (n,) the same points by
    CloudCompare's definition, ``filtered`` the pair of the filtered points inside coverage,
    ``srtm`` that of :func:`srtm_points`. ``full``: the same as ``original`` over all N
    points, NaN outside coverage, where the caller holds it already (saves the copy).
    """
    d_orig, c_orig = original
    orig, filt, srtm_figures = (cloud_figures(*x) for x in (original, filtered, srtm))
    cc_figures = distance_quantiles(cc_distance)
    if full is None:
        n = len(inside)
        distance = np.full(n, np.nan)
        distance[inside] = d_orig
        components = np.full((n, 3), np.nan)
        components[inside] = c_orig
    else:
        distance, components = full
    axes = orig["axes"]
    report = {
        "points": int(inside.sum()),
        "outside_coverage": int((~inside).sum()),
        "original": orig,
        "original_cloudcompare": cc_figures,
        "filtered": filt,
        "srtm": srtm_figures,
        "rmse_xyz_m": [axes[a]["rmse"] for a in "xyz"],
        "table5": axes,
        "near_threshold_m": float(near_threshold_m),
        "near_fraction": float(np.mean(np.abs(d_orig) <= near_threshold_m)),
        "knn": int(k),
        "coverage_gap_m": float(coverage_gap_m),
    }
    arrays = {"distance": distance, "components": components, "inside": inside,
              "filtered_distance": filtered[0], "srtm_distance": srtm[0]}
    log.info("accuracy: %d points, median |d| %.3f m (filtered %.3f m, SRTM %.3f m)",
             report["points"], orig["q50"], filt["q50"], srtm_figures["q50"])
    return report, arrays
