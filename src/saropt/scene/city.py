"""Procedural city: a seeded DSM with a material map, in UTM.

A street grid, rotated by a random angle, divides the scene into blocks; each block becomes
a perimeter block (buildings along its edges around an inner courtyard, facade segments of
different heights, flat or gabled roofs), detached houses with gardens, a tower on a podium,
large flat-roofed halls, a park with trees and a pond, or (one block near the centre) the
station hall with a low metal gable roof. Street trees line some streets. Heights are
above a gently undulating terrain (:mod:`saropt.scene.terrain`).

Everything is drawn from one ``numpy.random.Generator`` seeded by the area's ``seed``: the
same recipe and seed give the same city, bit for bit.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from saropt.scene.geometry import GridSpec
from saropt.scene.terrain import make_terrain

log = logging.getLogger(__name__)

#: material codes of the material map
#: (roof_flat is a gravel roof; bitumen and green roofs are the other flat-roof finishes;
#: soil: bare ground of a cleared or building site)
ASPHALT, PAVEMENT, ROOF_TILE, ROOF_FLAT, ROOF_METAL, GRASS, TREE, WATER = range(8)
ROOF_BITUMEN, ROOF_GREEN, SOIL = range(8, 11)
MATERIAL_NAMES = ("asphalt", "pavement", "roof_tile", "roof_flat", "roof_metal", "grass",
                  "tree", "water", "roof_bitumen", "roof_green", "soil")
#: finishes of flat roofs and their shares in a central European city: gravel, bitumen
#: membrane, extensive green roof [-]
FLAT_ROOF_FINISHES = ((ROOF_FLAT, 0.45), (ROOF_BITUMEN, 0.35), (ROOF_GREEN, 0.20))
#: sidewalk width inside each block edge [m]
SIDEWALK_M = 3.0
#: roof pitch of gabled roofs [deg]
GABLE_PITCH_DEG = 35.0
#: roof pitch of the station hall [deg]
HALL_PITCH_DEG = 12.0
#: depth of perimeter-block buildings [m] (min, max)
PERIMETER_DEPTH_M = (11.0, 16.0)
#: length of one facade segment of a perimeter block [m] (min, max)
SEGMENT_LENGTH_M = (14.0, 40.0)


@dataclass
class City:
    """The synthetic city on its UTM grid.

    Attributes
    ----------
    grid : the DSM grid.
    dsm : (rows, cols) float32 surface heights [m above the ellipsoid].
    ground : (rows, cols) float32 bare-earth heights [m].
    material : (rows, cols) uint8 codes (:data:`MATERIAL_NAMES`).
    building : (rows, cols) int32 building id (0 = none).
    buildings : one dict per building (id, kind, footprint corners (4, 2) E/N [m], base_m,
        height_m (eave above base), roof).
    trees : (n, 4) float64 (easting, northing, crown radius, height above ground) [m].
    clutter : :class:`~saropt.scene.epochs.Clutter` of the city at one date (cars, roof
        objects, furniture painted into ``dsm``), or None for the base city (none painted).
    epoch : the :class:`~saropt.scene.epochs.Epoch` the maps show, None for the base city.
    """

    grid: GridSpec
    dsm: np.ndarray
    ground: np.ndarray
    material: np.ndarray
    building: np.ndarray
    buildings: list = field(default_factory=list)
    trees: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    clutter: object | None = None
    epoch: object | None = None


class _Painter:
    """Rasterises rectangles and tree crowns (aligned with the rotated street grid)."""

    def __init__(self, grid: GridSpec, ground: np.ndarray, theta: float, centre):
        self.grid = grid
        self.ground = ground
        self.dsm = ground.copy()
        self.material = np.full(grid.shape, GRASS, np.uint8)
        self.building = np.zeros(grid.shape, np.int32)
        self.ct, self.st = np.cos(theta), np.sin(theta)
        self.centre = centre
        self.buildings: list[dict] = []

    def uv_to_en(self, u, v):
        e = self.centre[0] + self.ct * u - self.st * v
        n = self.centre[1] + self.st * u + self.ct * v
        return e, n

    def window(self, corners_en, pad=1):
        i, j = self.grid.en_to_ij(corners_en[:, 0], corners_en[:, 1])
        rows, cols = self.grid.shape
        i0, i1 = max(int(np.floor(i.min())) - pad, 0), min(int(np.ceil(i.max())) + pad + 1, rows)
        j0, j1 = max(int(np.floor(j.min())) - pad, 0), min(int(np.ceil(j.max())) + pad + 1, cols)
        if i0 >= i1 or j0 >= j1:
            return None
        ii, jj = np.mgrid[i0:i1, j0:j1]
        e, n = self.grid.ij_to_en(ii, jj)
        de, dn = e - self.centre[0], n - self.centre[1]
        u = self.ct * de + self.st * dn
        v = -self.st * de + self.ct * dn
        return (slice(i0, i1), slice(j0, j1)), u, v

    def rect_corners(self, uc, vc, hu, hv):
        uu = np.array([uc - hu, uc + hu, uc + hu, uc - hu])
        vv = np.array([vc - hv, vc - hv, vc + hv, vc + hv])
        return np.column_stack(self.uv_to_en(uu, vv))

    def ground_material(self, uc, vc, hu, hv, mat):
        corners = self.rect_corners(uc, vc, hu, hv)
        w = self.window(corners, pad=0)
        if w is None:
            return
        sl, u, v = w
        inside = (np.abs(u - uc) <= hu) & (np.abs(v - vc) <= hv)
        sub = self.material[sl]
        free = self.building[sl] == 0
        sub[inside & free] = mat

    def building_rect(self, uc, vc, hu, hv, height, roof, mat, kind, ridge_along_u=True,
                      pitch_deg=GABLE_PITCH_DEG):
        corners = self.rect_corners(uc, vc, hu, hv)
        w = self.window(corners)
        if w is None:
            return
        sl, u, v = w
        inside = (np.abs(u - uc) <= hu) & (np.abs(v - vc) <= hv)
        if not inside.any():
            return
        base = float(self.ground[sl][inside].min())
        if roof == "gable":
            half = hv if ridge_along_u else hu
            across = np.abs(v - vc) if ridge_along_u else np.abs(u - uc)
            ridge = np.tan(np.radians(pitch_deg)) * half
            z = base + height + ridge * (1.0 - across / half)
        else:
            z = np.full(u.shape, base + height)
        bid = len(self.buildings) + 1
        upd = inside & (z > self.dsm[sl])
        self.dsm[sl][upd] = z[upd].astype(np.float32)
        self.material[sl][upd] = mat
        self.building[sl][upd] = bid
        self.buildings.append({"id": bid, "kind": kind, "footprint_en": corners.tolist(),
                               "base_m": base, "height_m": float(height), "roof": roof})

    def trees(self, trees):
        for e0, n0, rad, hgt in trees:
            corners = np.array([[e0 - rad, n0 - rad], [e0 + rad, n0 + rad]])
            w = self.window(corners, pad=0)
            if w is None:
                continue
            sl, _, _ = w
            ii, jj = np.mgrid[sl]
            e, n = self.grid.ij_to_en(ii, jj)
            r2 = ((e - e0) ** 2 + (n - n0) ** 2) / rad ** 2
            crown = 0.6 * hgt
            g = self.ground[sl]
            z = g + (hgt - crown) + crown * np.sqrt(np.clip(1.0 - r2, 0.0, None))
            upd = (r2 < 1.0) & (z > self.dsm[sl])
            self.dsm[sl][upd] = z[upd].astype(np.float32)
            self.material[sl][upd] = TREE
            self.building[sl][upd] = 0


def flat_roof_finish(rng) -> int:
    """One flat-roof material code drawn with the shares of :data:`FLAT_ROOF_FINISHES`."""
    codes, shares = zip(*FLAT_ROOF_FINISHES)
    return int(codes[rng.choice(len(codes), p=np.array(shares) / sum(shares))])


def _flat_roof_finishes(pt: "_Painter", seed: int) -> None:
    """Give each flat-roofed building its finish (own stream: the layout does not change)."""
    rng = np.random.default_rng([seed, 36])
    lut = np.full(len(pt.buildings) + 1, ROOF_FLAT, np.uint8)
    for b in pt.buildings:
        if b["roof"] == "flat":
            lut[b["id"]] = flat_roof_finish(rng)
    sel = pt.material == ROOF_FLAT
    pt.material[sel] = lut[pt.building[sel]]


def _splits(rng, total, lo, hi):
    """Random lengths in [lo, hi] summing to total (the last one absorbs the rest)."""
    out, acc = [], 0.0
    while total - acc > hi:
        seg = rng.uniform(lo, hi)
        out.append(seg)
        acc += seg
    out.append(total - acc)
    return out


def _boundaries(rng, half_extent, block, street):
    """Block intervals [(start, end)] along one axis covering [-half_extent, half_extent]."""
    x = -half_extent - rng.uniform(0, block[1])
    out = []
    while x < half_extent:
        w = rng.uniform(*block)
        out.append((x, x + w))
        x += w + rng.uniform(*street)
    return out


def generate_city(recipe: dict, grid: GridSpec, mean_height_m: float, seed: int) -> City:
    """Build the city of an area recipe (``city`` section of the area file) on ``grid``."""
    rng = np.random.default_rng(seed)
    p = grid.posting_m
    ground = make_terrain(rng, grid.shape, p, mean_height_m, recipe["terrain_std_m"],
                          recipe["terrain_tilt_m_per_km"])
    rows, cols = grid.shape
    centre = grid.ij_to_en((rows - 1) / 2, (cols - 1) / 2)
    theta = np.radians(rng.uniform(-1, 1) * recipe["grid_rotation_deg"])
    pt = _Painter(grid, ground, theta, (float(centre[0]), float(centre[1])))
    half = 0.5 * np.hypot(rows * p, cols * p)
    hmin, hmax = recipe["building_height_m"]
    ub = _boundaries(rng, half, recipe["block_size_m"], recipe["street_width_m"])
    vb = _boundaries(rng, half, recipe["block_size_m"], recipe["street_width_m"])
    # streets: everything is asphalt first, blocks get pavement / grass
    pt.material[:] = ASPHALT
    kinds = ["perimeter", "detached", "commercial", "park", "tower"]
    weights = np.array([recipe["perimeter_fraction"], recipe["detached_fraction"],
                        recipe["commercial_fraction"], recipe["park_fraction"], 0.0])
    weights = weights / weights.sum()
    blocks = [(a, b) for a in ub for b in vb]
    centre_dist = [np.hypot((a[0] + a[1]) / 2, (b[0] + b[1]) / 2) for a, b in blocks]
    order = np.argsort(centre_dist)
    special = {}
    if recipe["hall"]:
        special[int(order[0])] = "hall"
    near = [int(k) for k in order[1:max(6, 4 * recipe["tower_count"])]]
    for k in rng.permutation(near)[: recipe["tower_count"]]:
        special[int(k)] = "tower"
    trees = []
    for k, ((u0, u1), (v0, v1)) in enumerate(blocks):
        kind = special.get(k) or kinds[rng.choice(len(kinds), p=weights)]
        uc, vc, hu, hv = (u0 + u1) / 2, (v0 + v1) / 2, (u1 - u0) / 2, (v1 - v0) / 2
        pt.ground_material(uc, vc, hu, hv, PAVEMENT)
        iu, iv = hu - SIDEWALK_M, hv - SIDEWALK_M
        if kind == "hall":
            # the station: a long low-pitched metal hall filling the block
            pt.building_rect(uc, vc, iu, iv, min(hmax, max(hmin, 14.0)), "gable", ROOF_METAL,
                             "hall", ridge_along_u=hu >= hv, pitch_deg=HALL_PITCH_DEG)
        elif kind == "tower":
            pt.building_rect(uc, vc, iu, iv, max(hmin, 8.0), "flat", ROOF_FLAT, "podium")
            side = rng.uniform(9, 15)
            pt.building_rect(uc + rng.uniform(-0.3, 0.3) * (iu - side), vc, side, side,
                             rng.uniform(0.7, 1.0) * hmax, "flat", ROOF_FLAT, "tower")
        elif kind == "perimeter":
            pt.ground_material(uc, vc, iu, iv, GRASS if rng.random() < 0.6 else PAVEMENT)
            d = rng.uniform(*PERIMETER_DEPTH_M)
            hbase = rng.uniform(hmin + 4, min(hmax, 26.0))
            sides = [("u", vc - iv + d / 2, uc - iu, uc + iu), ("u", vc + iv - d / 2, uc - iu, uc + iu),
                     ("v", uc - iu + d / 2, vc - iv + d, vc + iv - d),
                     ("v", uc + iu - d / 2, vc - iv + d, vc + iv - d)]
            for axis, pos, a0, a1 in sides:
                if a1 - a0 < 4:
                    continue
                x = a0
                for seg in _splits(rng, a1 - a0, *SEGMENT_LENGTH_M):
                    hh = float(np.clip(hbase + rng.normal(0, 3), hmin, hmax))
                    roof = "gable" if rng.random() < recipe["gable_fraction"] else "flat"
                    mat = ROOF_TILE if roof == "gable" else ROOF_FLAT
                    if axis == "u":
                        pt.building_rect(x + seg / 2, pos, seg / 2, d / 2, hh, roof, mat,
                                         "perimeter", ridge_along_u=True)
                    else:
                        pt.building_rect(pos, x + seg / 2, d / 2, seg / 2, hh, roof, mat,
                                         "perimeter", ridge_along_u=False)
                    x += seg
            for _ in range(rng.integers(0, 4)):
                trees.append((uc + rng.uniform(-0.5, 0.5) * (iu - d), vc + rng.uniform(-0.5, 0.5) * (iv - d),
                              rng.uniform(2.5, 4.5), rng.uniform(7, 14)))
        elif kind == "detached":
            pt.ground_material(uc, vc, iu, iv, GRASS)
            nu = max(int(2 * iu // 24), 1)
            nv = max(int(2 * iv // 22), 1)
            for a in range(nu):
                for b in range(nv):
                    cu = uc - iu + (a + 0.5) * 2 * iu / nu
                    cv = vc - iv + (b + 0.5) * 2 * iv / nv
                    if rng.random() < 0.15:
                        trees.append((cu, cv, rng.uniform(3, 5.5), rng.uniform(8, 16)))
                        continue
                    along = rng.random() < 0.5
                    lu, lv = rng.uniform(4.5, 7.5), rng.uniform(4, 5.5)
                    if not along:
                        lu, lv = lv, lu
                    pt.building_rect(cu, cv, lu, lv, min(max(hmin, rng.uniform(5.5, 8.5)), hmax),
                                     "gable", ROOF_TILE, "house", ridge_along_u=along)
                    trees.append((cu + rng.choice([-1, 1]) * (lu + 3.5), cv + rng.uniform(-lv, lv),
                                  rng.uniform(2, 4), rng.uniform(6, 12)))
        elif kind == "commercial":
            n = int(rng.integers(1, 4))
            for s in range(n):
                cu = uc - iu + (s + 0.5) * 2 * iu / n
                hh = float(np.clip(rng.uniform(10, 24), hmin, hmax))
                pt.building_rect(cu, vc, iu / n - 2.0, iv - rng.uniform(0, 0.3) * iv, hh, "flat",
                                 ROOF_FLAT, "commercial")
                if rng.random() < 0.6:  # rooftop plant room
                    pt.building_rect(cu + rng.uniform(-3, 3), vc + rng.uniform(-3, 3),
                                     rng.uniform(2, 5), rng.uniform(2, 5), hh + rng.uniform(2, 4),
                                     "flat", ROOF_FLAT, "rooftop")
        elif kind == "park":
            pt.ground_material(uc, vc, hu, hv, GRASS)
            if recipe["water"] and rng.random() < 0.5:
                pt.ground_material(uc, vc, 0.4 * hu, 0.3 * hv, WATER)
            n = int(rng.integers(6, 6 + int(hu * hv / 150)))
            for _ in range(n):
                trees.append((uc + rng.uniform(-1, 1) * iu, vc + rng.uniform(-1, 1) * iv,
                              rng.uniform(3, 6.5), rng.uniform(10, 22)))
    # street trees along the v-running streets of some block columns
    spacing = recipe["street_tree_spacing_m"]
    if spacing > 0:
        for (u0, u1) in ub:
            if rng.random() < 0.4:
                for vv in np.arange(-half, half, spacing):
                    trees.append((u1 + 2.5, vv + rng.uniform(-1, 1), rng.uniform(2.5, 4.0),
                                  rng.uniform(8, 14)))
    tr = np.array([(*pt.uv_to_en(u, v), r, h) for u, v, r, h in trees]).reshape(-1, 4)
    water = pt.material == WATER
    if water.any():
        pt.dsm[water] = np.float32(np.percentile(ground[water], 5) - 0.5)
    pt.trees(tr)
    _flat_roof_finishes(pt, seed)
    log.info("city: %d blocks, %d buildings, %d trees, rotation %.1f deg", len(blocks),
             len(pt.buildings), len(tr), np.degrees(theta))
    if water.any():  # the ground under water is the water surface (in place: painting is done)
        ground[water] = pt.dsm[water]
    return City(grid, pt.dsm, ground, pt.material, pt.building, pt.buildings, tr)
