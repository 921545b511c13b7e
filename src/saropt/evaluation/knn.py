"""k-nearest-neighbour plane distances (paper 3.5): the metric of :mod:`saropt.evaluation.api`.

For each point p, the plane fitted (least squares) to its k = 6 nearest reference points;
the perpendicular distance d = (p - c) . n from p to that plane (c the neighbours' centroid,
n the unit normal, oriented upwards), and its split into X, Y and Z: d * n.

Least-squares plane: the eigenvector of the smallest eigenvalue of the neighbours'
covariance (total least squares, as CloudCompare's "LS" local model). Neighbours come from
a ``scipy.spatial.cKDTree`` in 3-D; everything else is vectorised numpy, in chunks, so a
few million points need a few seconds and bounded memory. :func:`knn_plane_distances_loop`
is the plain per-point reference implementation kept for tests.

The k neighbours are a function of the query and of the reference *points* alone, not of the
tree or of the order of the points: ties in distance are broken by the coordinates (x, then
y, then z) and each set is fitted in that order. So a tree over any subset that holds the k
nearest points gives bit for bit the same distances as one over the whole reference, which
is what the blockwise evaluation (:mod:`saropt.evaluation.blocks`) relies on.

CloudCompare's C2C distance with a local model (``-C2C_DIST -MODEL LS KNN 6``) differs in
two details, reproduced with ``cloudcompare=True``: the k neighbours are those of the
query's *nearest reference point* (itself included), and the distance reported is the
smaller of |plane distance| and the nearest-neighbour distance.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from saropt.streaming import sizes
from saropt.errors import InputError
from saropt.parallel import PARALLEL_BODY_ERRORS, run_chunks

log = logging.getLogger(__name__)

#: nearest reference points per local plane (paper 3.5)
DEFAULT_KNN = 6
CHUNK_POINTS = sizes.KNN_CHUNK_POINTS  # saropt.streaming.sizes


@dataclass(frozen=True)
class PlaneDistances:
    """Point-to-local-plane distances of N points.

    distance : (N,) signed perpendicular distance [m], positive above the plane.
    components : (N, 3) the distance vector d * n split into X, Y, Z [m].
    normal : (N, 3) unit plane normals (n_z >= 0).
    nn_distance : (N,) 3-D distance to the nearest reference point [m].
    support_m : (N,) radius [m] around each point within which lie all the reference points
        its result depends on (the k-th neighbour distance; with ``cloudcompare=True`` the
        nearest-point distance plus that point's k-th neighbour distance): a tree over any
        subset holding them gives the same result. None where not computed.
    """

    distance: np.ndarray
    components: np.ndarray
    normal: np.ndarray
    nn_distance: np.ndarray
    support_m: np.ndarray | None = None


def check_xyz(xyz, name: str) -> np.ndarray:
    a = np.asarray(xyz, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"expected an (N, 3) array of x, y, z, got shape {a.shape}", field=name)
    if len(a) == 0:
        raise InputError("the point cloud is empty: nothing to evaluate", field=name)
    if not np.all(np.isfinite(a)):
        raise InputError("non-finite coordinates", field=name)
    return a


def reference_origin(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(3,) shift [m] for a reference whose bounding box is ``lo`` .. ``hi`` (3,): the box
    centre, floored to whole metres.

    A function of the box alone (exact in one streaming pass, unlike a mean), so every
    block of a blockwise evaluation subtracts the same origin as the whole-cloud tree.
    """
    return np.floor((np.asarray(lo, dtype=np.float64) + np.asarray(hi, dtype=np.float64)) / 2.0)


def build_reference_tree(reference: np.ndarray, k: int = DEFAULT_KNN, *,
                         origin: np.ndarray | None = None):
    """(cKDTree, origin) of a reference cloud, coordinates shifted by ``origin`` [m].

    Shifting by the reference's box centre (:func:`reference_origin`, the default) keeps
    UTM-sized numbers (5e6 m) out of the covariance sums, where they would cost digits.
    """
    ref = check_xyz(reference, "reference")
    if len(ref) < max(k, 3):
        raise InputError(f"reference has {len(ref)} points, need at least {max(k, 3)}",
                         field="reference")
    if origin is None:
        origin = reference_origin(ref.min(axis=0), ref.max(axis=0))
    # sliding-midpoint splits without median balancing build 3-4x faster on millions of
    # airborne-LiDAR points and query as fast (scipy docs: balanced_tree, compact_nodes)
    return cKDTree(ref - origin, balanced_tree=False, compact_nodes=False), origin


def fit_planes(nbr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (n, 3) and upward unit normals (n, 3) of neighbour sets (n, k, 3)."""
    centroid = nbr.mean(axis=1)
    q = nbr - centroid[:, None, :]
    cov = np.einsum("nki,nkj->nij", q, q)
    _, vec = np.linalg.eigh(cov)  # ascending eigenvalues
    normal = vec[:, :, 0]
    normal = np.where(normal[:, 2:3] < 0, -normal, normal)
    return centroid, normal


@njit(cache=True)
def _null_vector(a00, a11, a22, a01, a02, a12, lam):
    """Unit eigenvector of the symmetric 3x3 (a..) for eigenvalue ``lam``: the longest
    cross product of two rows of (A - lam I)."""
    r0x, r0y, r0z = a00 - lam, a01, a02
    r1x, r1y, r1z = a01, a11 - lam, a12
    r2x, r2y, r2z = a02, a12, a22 - lam
    best, vx, vy, vz = -1.0, 0.0, 0.0, 1.0
    for px, py, pz, qx, qy, qz in ((r0x, r0y, r0z, r1x, r1y, r1z), (r0x, r0y, r0z, r2x, r2y, r2z),
                                   (r1x, r1y, r1z, r2x, r2y, r2z)):
        cx, cy, cz = py * qz - pz * qy, pz * qx - px * qz, px * qy - py * qx
        n2 = cx * cx + cy * cy + cz * cz
        if n2 > best:
            best, vx, vy, vz = n2, cx, cy, cz
    n = np.sqrt(best)
    if n == 0.0:
        return 0.0, 0.0, 1.0
    return vx / n, vy / n, vz / n


@njit(cache=True, nogil=True, error_model=PARALLEL_BODY_ERRORS)
def _planes_kernel(nbr: np.ndarray, centroid: np.ndarray, normal: np.ndarray, i0: int,
                   i1: int) -> None:
    """Numba version of :func:`fit_planes`: closed-form symmetric 3x3 eigen-decomposition.

    Eigenvalues by Smith's trigonometric formula (Smith 1961, CACM 4(4) p. 168); the
    eigenvector of the smallest one as the longest cross product of two rows of
    (C - lambda_min I). When the two smallest eigenvalues coincide (collinear neighbours) the
    plane normal is any vector orthogonal to the line: the one closest to vertical is taken.
    Neighbour sets i0..i1 (:func:`fit_planes_fast` runs ranges in parallel).
    """
    k = nbr.shape[1]
    for i in range(i0, i1):
        cx = cy = cz = 0.0
        for j in range(k):
            cx += nbr[i, j, 0]
            cy += nbr[i, j, 1]
            cz += nbr[i, j, 2]
        cx /= k
        cy /= k
        cz /= k
        a00 = a11 = a22 = a01 = a02 = a12 = 0.0
        for j in range(k):
            dx = nbr[i, j, 0] - cx
            dy = nbr[i, j, 1] - cy
            dz = nbr[i, j, 2] - cz
            a00 += dx * dx
            a11 += dy * dy
            a22 += dz * dz
            a01 += dx * dy
            a02 += dx * dz
            a12 += dy * dz
        centroid[i, 0], centroid[i, 1], centroid[i, 2] = cx, cy, cz
        q = (a00 + a11 + a22) / 3.0
        p1 = a01 * a01 + a02 * a02 + a12 * a12
        p2 = (a00 - q) ** 2 + (a11 - q) ** 2 + (a22 - q) ** 2 + 2.0 * p1
        nx, ny, nz = 0.0, 0.0, 1.0
        if p2 > 0.0:
            pp = np.sqrt(p2 / 6.0)
            b00, b11, b22 = (a00 - q) / pp, (a11 - q) / pp, (a22 - q) / pp
            b01, b02, b12 = a01 / pp, a02 / pp, a12 / pp
            det = (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
                   + b02 * (b01 * b12 - b11 * b02))
            r = min(max(det / 2.0, -1.0), 1.0)
            phi = np.arccos(r) / 3.0
            l1 = q + 2.0 * pp * np.cos(phi)
            l3 = q + 2.0 * pp * np.cos(phi + 2.0 * np.pi / 3.0)
            l2 = 3.0 * q - l1 - l3
            if l2 - l3 > 1e-12 * l1:
                nx, ny, nz = _null_vector(a00, a11, a22, a01, a02, a12, l3)
            else:
                # collinear: the line direction u is the eigenvector of l1; the normal is
                # the vertical minus its component along u
                ux, uy, uz = _null_vector(a00, a11, a22, a01, a02, a12, l1)
                if abs(uz) < 0.999999:
                    nx, ny, nz = -uz * ux, -uz * uy, 1.0 - uz * uz
                else:  # a vertical line: any horizontal normal
                    nx, ny, nz = 1.0, 0.0, 0.0
                nn = np.sqrt(nx * nx + ny * ny + nz * nz)
                nx, ny, nz = nx / nn, ny / nn, nz / nn
        if nz < 0.0:
            nx, ny, nz = -nx, -ny, -nz
        normal[i, 0], normal[i, 1], normal[i, 2] = nx, ny, nz


def fit_planes_fast(nbr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids and upward normals of neighbour sets (n, k, 3), by :func:`_planes_kernel`."""
    nbr = np.ascontiguousarray(nbr, dtype=np.float64)
    centroid = np.empty((nbr.shape[0], 3))
    normal = np.empty((nbr.shape[0], 3))
    run_chunks(_planes_kernel, nbr.shape[0], nbr, centroid, normal)
    return centroid, normal


def knn_plane_distances(
    points: np.ndarray,
    reference: np.ndarray | None = None,
    *,
    k: int = DEFAULT_KNN,
    tree=None,
    cloudcompare: bool = False,
    workers: int = 1,
    use_numba: bool = True,
) -> PlaneDistances:
    """Distance of each point to the LS plane of its k nearest reference points (paper 3.5).

    Parameters
    ----------
    points : (N, 3) x, y, z [m] in the same metric CRS as the reference.
    reference : (M, 3) reference (LiDAR) points [m]; or give ``tree``.
    k : neighbours per plane (paper: 6).
    tree : ``build_reference_tree(reference)`` result, to reuse for several clouds.
    cloudcompare : reproduce CloudCompare's C2C local-model distance (see module docstring);
        then ``distance`` is unsigned and ``components`` is |d| * n.
    workers : threads for the kd-tree queries (-1: all).
    use_numba : planes by the compiled kernel (default) or the numpy reference
        :func:`fit_planes` (LAPACK eigh).

    Returns
    -------
    PlaneDistances
    """
    pts = check_xyz(points, "points")
    if tree is None:
        if reference is None:
            raise InputError("give reference or tree", field="reference")
        tree = build_reference_tree(reference, k)
    kd, origin = tree
    n = len(pts)
    dist = np.empty(n)
    normals = np.empty((n, 3))
    nn = np.empty(n)
    support = np.empty(n)
    for s in range(0, n, CHUNK_POINTS):
        p = pts[s:s + CHUNK_POINTS] - origin
        sl = slice(s, s + len(p))
        if cloudcompare:
            d0, q0 = _nearest_canonical(kd, p, 1, workers)
            dk, nbr = _nearest_canonical(kd, q0[:, 0], k, workers)
            nn[sl] = d0[:, 0]
            support[sl] = d0[:, 0] + dk[:, -1]
        else:
            dk, nbr = _nearest_canonical(kd, p, k, workers)
            nn[sl] = dk[:, 0]
            support[sl] = dk[:, -1]
        centroid, normal = (fit_planes_fast if use_numba else fit_planes)(nbr)
        d = np.einsum("ni,ni->n", p - centroid, normal)
        if cloudcompare:
            d = np.minimum(np.abs(d), nn[sl])
        dist[sl] = d
        normals[sl] = normal
    return PlaneDistances(dist, dist[:, None] * normals, normals, nn, support)


def _nearest_canonical(kd, p: np.ndarray, k: int, workers: int = 1):
    """The k nearest tree points of each query, ties in distance broken by coordinates.

    Parameters
    ----------
    kd : cKDTree with at least k points.
    p : (n, 3) queries in the tree's (shifted) coordinates [m].

    Returns
    -------
    dist : (n, k) ascending distances [m].
    nbr : (n, k, 3) the neighbours' coordinates in that order, equal distances ordered by
        x, then y, then z: a function of ``p`` and of the tree's point set alone.
    """
    n = len(p)
    kk = min(k + 1, kd.n)  # one more, to see a tie at the k-th place
    dk, idx = kd.query(p, k=kk, workers=workers)
    dk, idx = dk.reshape(n, kk), idx.reshape(n, kk)
    dist, nbr = dk[:, :k].copy(), kd.data[idx[:, :k]]
    # rare (duplicate LiDAR points, coordinates on a common lattice): equal distances among
    # the first k + 1, whose order or whose k-th member the tree's layout would decide
    for i in np.flatnonzero(np.any(dk[:, 1:] == dk[:, :-1], axis=1)):
        dist[i], nbr[i] = _tied_neighbours(kd, p[i], k)
    return dist, nbr


def _tied_neighbours(kd, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(k,) distances and (k, 3) coordinates of the k nearest tree points of one query (3,),
    ordered by (distance, x, y, z), with every point tied at the k-th distance considered."""
    m = min(2 * k + 2, kd.n)
    while True:
        d, j = kd.query(q, k=m)
        d, j = np.atleast_1d(d), np.atleast_1d(j)
        if m == kd.n or d[-1] > d[k - 1]:
            break
        m = min(2 * m, kd.n)
    keep = d <= d[k - 1]
    cand, dc = kd.data[j[keep]], d[keep]
    order = np.lexsort((cand[:, 2], cand[:, 1], cand[:, 0], dc))[:k]
    return dc[order], cand[order]


def knn_plane_distances_loop(points: np.ndarray, reference: np.ndarray, k: int = DEFAULT_KNN):
    """Plain per-point reference of :func:`knn_plane_distances` (brute force, SVD): (N,) d."""
    pts = check_xyz(points, "points")
    ref = check_xyz(reference, "reference")
    origin = ref.mean(axis=0)
    out = np.empty(len(pts))
    for i, p in enumerate(pts):
        idx = np.argsort(np.sum((ref - p) ** 2, axis=1))[:k]
        nbr = ref[idx] - origin
        c = nbr.mean(axis=0)
        normal = np.linalg.svd(nbr - c)[2][-1]
        if normal[2] < 0:
            normal = -normal
        out[i] = (p - origin - c) @ normal
    return out
