"""Reference data of a synthetic area: airborne LiDAR, an SRTM-like DEM, tie and check points.

- LiDAR: uniformly random points at ``density`` per square metre over the study box,
  heights sampled (bilinear) from the truth DSM plus Gaussian noise (centimetres), like an
  airborne survey's first returns.
- SRTM-like DEM: 1 arc-second posts; each post is the 30 m box mean of the DSM (SRTM's
  C-band sees a blurred city), Gaussian-smoothed over about a post, plus a constant bias,
  spatially correlated noise and white noise, rounded to whole metres and converted to
  EGM96 geoid heights as SRTM is delivered (:func:`saropt.geoid.ellipsoid_to_geoid`).
- Tie / check points: building corners at the wall foot (outside the footprint) and
  flat-roof corners (1 m inside), kept only where both sensors see them (no radar shadow,
  no optical occlusion), spread by farthest-point sampling, projected with the rigorous
  models and "measured" with Gaussian sub-pixel noise; the true coordinates and heights are
  kept in ``truth_*`` columns.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np
from numba import njit

from saropt.streaming import sizes
from saropt.io.points import PointTable
from saropt.scene.raycast import bilinear, local_max_map, march_direction, occluded
from saropt.scene.terrain import smooth_noise

log = logging.getLogger(__name__)

#: SRTM post spacing [deg] (1 arc-second)
SRTM_POST_DEG = 1.0 / 3600.0
#: box over which SRTM averages the surface [m]
SRTM_FOOTPRINT_M = 30.0
#: distance of wall-foot points outside the footprint corner and of roof points inside [m]
FOOT_OFFSET_M = 0.4
ROOF_INSET_M = 1.0
#: occlusion tolerance of the visibility tests [m]
VIS_EPS_M = 0.2
LIDAR_CHUNK_POINTS = sizes.LIDAR_CHUNK_POINTS  # saropt.streaming.sizes


@njit(cache=True)
def _sample(dsm, i, j):
    out = np.empty(i.size)
    for k in range(i.size):
        out[k] = bilinear(dsm, i[k], j[k])
    return out


@njit(cache=True)
def _visible(dsm, zmax, i, j, z, di, dj, rise):
    out = np.empty(i.size, np.bool_)
    z_top = dsm.max() + 1.0
    for k in range(i.size):
        out[k] = not occluded(dsm, zmax, i[k], j[k], z[k], di, dj, rise, z_top, VIS_EPS_M)
    return out


def lidar_count(box_en, density_per_m2: float) -> int:
    """Number of LiDAR points over box_en ((e0, e1), (n0, n1)) [m] at density [1/m^2]."""
    (e0, e1), (n0, n1) = box_en
    return int(round((e1 - e0) * (n1 - n0) * density_per_m2))


def sample_lidar(city, box_en, density_per_m2: float, noise_m: float, seed: int) -> np.ndarray:
    """(N, 3) LiDAR points (easting, northing, ellipsoidal height) [m] over box_en
    ((e0, e1), (n0, n1)), all at once: the reference of :func:`lidar_chunks`."""
    rng = np.random.default_rng([seed, 31])
    (e0, e1), (n0, n1) = box_en
    n = lidar_count(box_en, density_per_m2)
    e = rng.uniform(e0, e1, n)
    no = rng.uniform(n0, n1, n)
    i, j = city.grid.en_to_ij(e, no)
    z = _sample(city.dsm, i, j) + rng.normal(0.0, noise_m, n)
    return np.column_stack([e, no, z])


def _advanced(rng: np.random.Generator, draws: int) -> np.random.Generator:
    """A copy of ``rng`` moved on by ``draws`` 64-bit words (PCG64 ``advance``)."""
    bits = type(rng.bit_generator)()
    bits.state = rng.bit_generator.state
    bits.advance(int(draws))  # type: ignore[attr-defined]  # PCG64 (default_rng's) has advance
    return np.random.Generator(bits)


def lidar_chunks(city, box_en, density_per_m2: float, noise_m: float, seed: int, *,
                 chunk_points: int = LIDAR_CHUNK_POINTS):
    """:func:`sample_lidar`'s points as a sequence of (k, 3) float64 blocks of at most
    ``chunk_points``, in order: concatenated they are its array bit for bit.

    sample_lidar draws all N eastings, then all N northings, then all N noise values from
    one PCG64 stream. A uniform double takes one 64-bit word, so the northings start N
    words and the noise 2 N words into the stream: three copies of the generator, moved on
    by 0, N and 2 N words, each drawn in order chunk by chunk (a normal draw may take more
    than one word, which is why the noise is the last block of the stream and drawn in
    sequence). Memory: a few chunks, whatever N.
    """
    rng = np.random.default_rng([seed, 31])
    (e0, e1), (n0, n1) = box_en
    n = lidar_count(box_en, density_per_m2)
    east, north, noise = rng, _advanced(rng, n), _advanced(rng, 2 * n)
    for k0 in range(0, n, max(int(chunk_points), 1)):
        k = min(int(chunk_points), n - k0)
        e = east.uniform(e0, e1, k)
        no = north.uniform(n0, n1, k)
        i, j = city.grid.en_to_ij(e, no)
        z = _sample(city.dsm, i, j) + noise.normal(0.0, noise_m, k)
        yield np.column_stack([e, no, z])


def lidar_bounds(chunks) -> tuple[np.ndarray | None, np.ndarray | None, int]:
    """Exact (3,) minimum and maximum and the count over an iterable of (k, 3) blocks
    (None, None, 0 without any point): what a chunked LAS writer needs up front."""
    lo = hi = None
    count = 0
    for xyz in chunks:
        if not len(xyz):
            continue
        count += len(xyz)
        a, b = xyz.min(axis=0), xyz.max(axis=0)
        lo = a if lo is None else np.minimum(lo, a)
        hi = b if hi is None else np.maximum(hi, b)
    return lo, hi, count


def make_srtm(city, *, bias_m: float, noise_m: float, seed: int):
    """SRTM-like DEM over the DSM: (geoid heights (rows, cols) float64, transform, lon/lat of
    the top-left post edge)."""
    from affine import Affine

    from saropt.geoid import ellipsoid_to_geoid

    rng = np.random.default_rng([seed, 32])
    g = city.grid
    rows, cols = g.shape
    lon, lat = g.ij_to_lonlat(np.array([0, 0, rows - 1, rows - 1]), np.array([0, cols - 1, 0, cols - 1]))
    lon0 = np.ceil(lon.min() / SRTM_POST_DEG) * SRTM_POST_DEG
    lat1 = np.floor(lat.max() / SRTM_POST_DEG) * SRTM_POST_DEG
    nlon = int((lon.max() - lon0) / SRTM_POST_DEG)
    nlat = int((lat1 - lat.min()) / SRTM_POST_DEG)
    plon = lon0 + (np.arange(nlon) + 0.5) * SRTM_POST_DEG
    plat = lat1 - (np.arange(nlat) + 0.5) * SRTM_POST_DEG
    LON, LAT = np.meshgrid(plon, plat)
    k = max(int(SRTM_FOOTPRINT_M / g.posting_m) | 1, 1)
    mean = cv2.blur(city.dsm.astype(np.float32), (k, k))
    i, j = g.lonlat_to_ij(LON.ravel(), LAT.ravel())
    h = _sample(mean, i, j).reshape(LON.shape)
    h = cv2.GaussianBlur(h.astype(np.float32), (0, 0), 1.0).astype(np.float64)
    h += bias_m + noise_m * (0.8 * smooth_noise(rng, h.shape, 3.0) + 0.6 * rng.standard_normal(h.shape))
    geoid = np.round(ellipsoid_to_geoid(LON, LAT, h))
    transform = Affine(SRTM_POST_DEG, 0, lon0, 0, -SRTM_POST_DEG, lat1)
    return geoid, transform


def _corner_candidates(city, box_en, exclude=frozenset()):
    feet, roofs = [], []
    (e0, e1), (n0, n1) = box_en
    for b in city.buildings:
        fp = np.asarray(b["footprint_en"])
        c = fp.mean(0)
        if (not (e0 < c[0] < e1 and n0 < c[1] < n1) or b["kind"] == "rooftop"
                or b["id"] in exclude):
            continue
        for corner in fp:
            d = corner - c
            u = d / np.linalg.norm(d)
            feet.append(corner + u * FOOT_OFFSET_M * np.sqrt(2))
            if b["roof"] == "flat":
                roofs.append(corner - u * ROOF_INSET_M * np.sqrt(2))
    return np.array(feet).reshape(-1, 2), np.array(roofs).reshape(-1, 2)


def _spread(xy, n, rng):
    """Indices of n points of xy chosen by farthest-point sampling from a random start."""
    if len(xy) <= n:
        return np.arange(len(xy))
    idx = [int(rng.integers(len(xy)))]
    d = np.linalg.norm(xy - xy[idx[0]], axis=1)
    for _ in range(n - 1):
        k = int(np.argmax(d))
        idx.append(k)
        d = np.minimum(d, np.linalg.norm(xy - xy[k], axis=1))
    return np.array(idx)


def select_points(city, sar_model, opt_model, sar_enu, opt_enu, box_en, *, n_tie: int,
                  n_check: int, noise_px: float, seed: int, sar_half_px=None, opt_half_px=None,
                  zmax_map=None, exclude_buildings=()):
    """Tie and check point tables (raw image geometries) of corners both sensors see.

    exclude_buildings : ids of buildings that change between the dates (no operator picks
    a tie point on a building that one image does not show as the other).
    sar_half_px, opt_half_px : (rows, cols) half-sizes around each raw image's centre that
    the points must lie within (so that they fall inside the cropped sub-scenes).
    zmax_map : :func:`~saropt.scene.raycast.local_max_map` of ``city.dsm``, if at hand.
    """
    from saropt.geodesy import utm_to_lonlat

    rng = np.random.default_rng([seed, 33])
    g = city.grid
    zmax = local_max_map(city.dsm) if zmax_map is None else zmax_map
    feet, roofs = _corner_candidates(city, box_en, set(exclude_buildings))
    kinds = np.array(["wall_foot"] * len(feet) + ["roof_corner"] * len(roofs))
    en = np.vstack([feet, roofs])
    i, j = g.en_to_ij(en[:, 0], en[:, 1])
    z = _sample(city.dsm, i, j)
    z_feet = _sample(city.ground, i, j)
    z = np.where(kinds == "wall_foot", z_feet, z)
    # a wall-foot point must be on the ground, a roof point on the flat roof
    flat = np.abs(_sample(city.dsm, i, j) - z) < 0.05
    vis = flat.copy()
    for enu in (sar_enu, opt_enu):
        di, dj, rise = march_direction(enu, g.posting_m)
        vis &= _visible(city.dsm, zmax, i, j, z + 0.02, di, dj, rise)
    lon, lat = utm_to_lonlat(en[:, 0], en[:, 1], g.epsg)
    for model, half in ((sar_model, sar_half_px), (opt_model, opt_half_px)):
        if half is not None and vis.any():
            r, c = model.project(lon[vis], lat[vis], z[vis])
            rc, cc = (model.shape[0] - 1) / 2, (model.shape[1] - 1) / 2
            inside = (np.abs(r - rc) < half[0]) & (np.abs(c - cc) < half[1])
            vis[np.flatnonzero(vis)[~inside]] = False
    en, z, kinds = en[vis], z[vis], kinds[vis]
    if len(en) < n_tie + n_check:
        log.warning("only %d visible corner candidates for %d tie + %d check points", len(en),
                    n_tie, n_check)
    pick = _spread(en, min(n_tie + n_check, len(en)), rng)
    tie_idx = pick[:n_tie]
    chk_idx = pick[n_tie:]
    lon, lat = lon[vis], lat[vis]

    def table(idx, prefix):
        sr, sc = sar_model.project(lon[idx], lat[idx], z[idx])
        orr, oc = opt_model.project(lon[idx], lat[idx], z[idx])
        noise = rng.normal(0.0, noise_px, (4, len(idx)))
        extra = {"height_m": z[idx], "lon": lon[idx], "lat": lat[idx],
                 "kind": kinds[idx],
                 "truth_sar_row": sr, "truth_sar_col": sc, "truth_opt_row": orr,
                 "truth_opt_col": oc}
        ids = [f"{prefix}{k + 1:02d}" for k in range(len(idx))]
        return PointTable(np.array(ids), sr + noise[0], sc + noise[1], orr + noise[2],
                          oc + noise[3], extra)

    return table(tie_idx, "T"), table(chk_idx, "C")
