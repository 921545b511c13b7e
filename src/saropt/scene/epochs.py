"""What stands in the city at each acquisition date.

Real SAR-optical pairs are years apart (the paper's: about 3 and 5 years): parked cars do
not survive, roof objects and street furniture come and go, trees are in leaf or not, and
some buildings are built, demolished or re-roofed. The two renderers therefore never see
one city: each sees the city *at its own date*, built here from the base city of
:func:`~saropt.scene.city.generate_city` (terrain, buildings, trees, water):

- **clutter objects** (roof objects, cars on asphalt, street furniture on pavement) are
  painted into the epoch's DSM as boxes (the SAR sees their walls and double bounce, the
  optical their shading and cast shadow). An object kind with persistence time ``tau``
  survives from one date to the other with probability ``exp(-dt / tau)``: a share of each
  kind is drawn once for both dates, the rest independently per date, so each date keeps
  the kind's density. Cars (tau one day) are drawn anew for every image.
- **buildings**: a share per year of separation is built or demolished between the dates
  (absent at one of them: bare ground, a cleared site), another share re-roofed (another
  roof material at the later date).
- **vegetation**: leaf-on or leaf-off from the date and hemisphere
  (:func:`leaf_on`); the renderers give bare crowns their own laws.

Each object carries a random identity key in (0, 1); the renderers turn it into their own,
independent brightness (:func:`object_noise`), so objects share geometry, never radiometry.
The LiDAR and the truth DSM are of the SAR date (:data:`REFERENCE_EPOCH`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

log = logging.getLogger(__name__)

#: clutter object kinds in :attr:`Clutter.kind`
NO_OBJECT, ROOF_OBJECT, CAR, FURNITURE = range(4)
#: epoch names, in the order of their random streams; the LiDAR / truth DSM is of the SAR's
EPOCHS = ("sar", "optical")
REFERENCE_EPOCH = "sar"
#: roof objects (chimneys, vents, dormers, skylights) per square metre of roof [1/m^2]
ROOF_OBJECT_DENSITY = 1.0 / 35.0
#: half size [m] and height above the roof [m] of raised roof objects (min, max)
ROOF_OBJECT_HALF_M = (0.4, 1.0)
ROOF_OBJECT_HEIGHT_M = (0.6, 2.0)
#: share of roof objects that are flush (skylights, roof windows) and their height [m]
FLUSH_FRACTION = 0.35
FLUSH_HEIGHT_M = 0.15
#: parked cars per square metre of asphalt [1/m^2], half sizes [m] and height [m]
CAR_DENSITY = 1.0 / 250.0
CAR_HALF_M = (1.0, 2.2)
CAR_HEIGHT_M = (1.4, 1.7)
#: street furniture (poles, bins, kiosks) per square metre of pavement [1/m^2]
FURNITURE_DENSITY = 1.0 / 400.0
FURNITURE_HALF_M = (0.25, 0.75)
FURNITURE_HEIGHT_M = (0.8, 3.0)
#: persistence time of each object kind [years]: parked cars a day, roof objects (vents,
#: antennas, skylights, solar panels) 15 years, street furniture 10 years
PERSISTENCE_YEARS = {ROOF_OBJECT: 15.0, CAR: 1.0 / 365.25, FURNITURE: 10.0}
#: share of buildings built or demolished per year between the dates [1/year] (European
#: inner cities renew about 1 % of their stock a year), share re-roofed per year [1/year]
BUILDING_CHANGE_PER_YEAR = 0.01
REROOF_PER_YEAR = 0.015
#: separations beyond this count as this [years]
MAX_YEARS = 10.0
#: building kinds that may be built or demolished whole (towers, podiums, the hall and
#: rooftop plant rooms carry or stand on other buildings)
CHANGEABLE_KINDS = ("house", "perimeter", "commercial")
#: leaf-on season in the northern hemisphere, day of year (1 May - 31 October) [day]
LEAF_ON_DAYS = (121, 304)
#: seconds per Julian year [s]
YEAR_S = 365.25 * 86400.0


@dataclass
class Clutter:
    """The clutter objects of one epoch on the DSM grid.

    Attributes
    ----------
    kind : (rows, cols) uint8 object kind (:data:`NO_OBJECT` ...).
    key : (rows, cols) float32 identity key of the object in (0, 1), constant over it.
    centre : (rows, cols) bool, one cell per object (its point scatterer).
    """

    kind: np.ndarray
    key: np.ndarray
    centre: np.ndarray


@dataclass(frozen=True)
class Epoch:
    """One acquisition date: ``name`` (one of :data:`EPOCHS`), ``date`` (datetime64[s]),
    ``leaf_on``."""

    name: str
    date: np.datetime64
    leaf_on: bool


@dataclass(frozen=True)
class ChangePlan:
    """What differs between the two dates.

    Attributes
    ----------
    years_apart : |date_optical - date_sar| [years].
    absent : {epoch name: building ids absent at that date} (built after it / demolished
        before it).
    reroofed : {building id: roof material code at the later date}.
    later : the later epoch's name.
    """

    years_apart: float
    absent: dict = field(default_factory=dict)
    reroofed: dict = field(default_factory=dict)
    later: str = "sar"

    @property
    def changed_buildings(self) -> set:
        """Ids of every building that differs between the dates."""
        out = set(self.reroofed)
        for ids in self.absent.values():
            out |= set(ids)
        return out

    def to_dict(self) -> dict:
        return {"years_apart": self.years_apart, "later_epoch": self.later,
                "absent_buildings": {k: sorted(int(i) for i in v) for k, v in self.absent.items()},
                "reroofed_buildings": len(self.reroofed)}


def leaf_on(date, lat_deg: float) -> bool:
    """Whether deciduous trees are in leaf at ``date`` (UTC) and latitude [deg]: day of year
    in :data:`LEAF_ON_DAYS`, shifted by half a year south of the equator."""
    d = np.datetime64(date, "D")
    doy = int((d - d.astype("datetime64[Y]")).astype(int)) + 1
    if lat_deg < 0:
        doy = (doy + 182) % 365 + 1
    return LEAF_ON_DAYS[0] <= doy <= LEAF_ON_DAYS[1]


def epochs(sar_date, optical_date, lat_deg: float) -> dict:
    """{name: :class:`Epoch`} of the SAR and the optical acquisition."""
    out = {}
    for name, d in zip(EPOCHS, (sar_date, optical_date)):
        t = np.datetime64(str(d).replace("Z", ""), "s")
        out[name] = Epoch(name, t, leaf_on(t, lat_deg))
    return out


def years_between(a: Epoch, b: Epoch) -> float:
    return abs(float((a.date - b.date) / np.timedelta64(1, "s"))) / YEAR_S


def plan_changes(city, eps: dict, seed: int) -> ChangePlan:
    """Draw which buildings change between the two dates (own stream: the city's layout does
    not depend on it). A building built or demolished is absent at the earlier or the later
    date, half each; a re-roofed one gets another roof material at the later date."""
    from saropt.scene.city import ROOF_METAL, ROOF_TILE, flat_roof_finish

    rng = np.random.default_rng([seed, 34])
    a, b = eps["sar"], eps["optical"]
    years = years_between(a, b)
    later = "sar" if a.date >= b.date else "optical"
    earlier = "optical" if later == "sar" else "sar"
    y = min(years, MAX_YEARS)
    ids = np.array([bd["id"] for bd in city.buildings if bd["kind"] in CHANGEABLE_KINDS], int)
    n_change = int(rng.binomial(len(ids), min(BUILDING_CHANGE_PER_YEAR * y, 1.0))) if len(ids) else 0
    pick = rng.permutation(ids)[:n_change] if n_change else np.zeros(0, int)
    built = rng.random(len(pick)) < 0.5
    absent = {earlier: set(int(i) for i in pick[built]), later: set(int(i) for i in pick[~built])}
    rest = np.setdiff1d(ids, pick)
    n_roof = int(rng.binomial(len(rest), min(REROOF_PER_YEAR * y, 1.0))) if len(rest) else 0
    reroofed = {}
    roofs = {bd["id"]: bd["roof"] for bd in city.buildings}
    for bid in rng.permutation(rest)[:n_roof]:
        if roofs[int(bid)] == "gable":  # new tiles or a metal roof
            reroofed[int(bid)] = int(ROOF_METAL if rng.random() < 0.4 else ROOF_TILE)
        else:  # a new membrane, gravel, a green or a metal roof: another law and texture
            reroofed[int(bid)] = int(ROOF_METAL if rng.random() < 0.3 else flat_roof_finish(rng))
    plan = ChangePlan(years, absent, reroofed, later)
    log.info("changes over %.2f years: %d buildings built / demolished, %d re-roofed", years,
             n_change, len(reroofed))
    return plan


def object_noise(key, stream: int):
    """A unit-std uniform draw per object from its identity ``key`` (a hash of it), one
    independent draw per renderer ``stream``; constant over each object's cells."""
    h = np.modf(np.abs(np.asarray(key, np.float64)) * (9973.0 + 7919.0 * stream))[0]
    return np.sqrt(3.0) * (2.0 * h - 1.0)


def _boxes(rng, cells, density, area_cell, shape, half_m, height_m, posting):
    """Random boxes on a subset of cells: (i0, i1, j0, j1, height, key, ci, cj) per object."""
    n = int(rng.poisson(cells.size * area_cell * density)) if cells.size else 0
    n = min(n, cells.size)
    if n == 0:
        return []
    pick = rng.choice(cells, n, replace=False)
    ci, cj = np.unravel_index(pick, shape)
    hu = rng.uniform(*half_m, n) / posting
    hv = rng.uniform(half_m[0], max(half_m[0], 0.6 * half_m[1]), n) / posting
    swap = rng.random(n) < 0.5
    hi_, hj_ = np.where(swap, hv, hu), np.where(swap, hu, hv)
    hh = rng.uniform(*height_m, n)
    key = rng.uniform(0.0, 1.0, n)
    flush = rng.random(n) < FLUSH_FRACTION
    out = []
    for k in range(n):
        a, b = max(int(round(hi_[k])), 0), max(int(round(hj_[k])), 0)
        out.append((max(ci[k] - a, 0), min(ci[k] + a + 1, shape[0]), max(cj[k] - b, 0),
                    min(cj[k] + b + 1, shape[1]), hh[k], key[k], ci[k], cj[k], flush[k]))
    return out


_GROUPS = (
    (ROOF_OBJECT, ROOF_OBJECT_DENSITY, ROOF_OBJECT_HALF_M, ROOF_OBJECT_HEIGHT_M),
    (CAR, CAR_DENSITY, CAR_HALF_M, CAR_HEIGHT_M),
    (FURNITURE, FURNITURE_DENSITY, FURNITURE_HALF_M, FURNITURE_HEIGHT_M),
)


def _cells(kind, material, building, codes):
    flat_b, flat_m = building.ravel(), material.ravel()
    if kind == ROOF_OBJECT:
        return np.flatnonzero(flat_b > 0)
    code = codes["asphalt"] if kind == CAR else codes["pavement"]
    return np.flatnonzero((flat_b == 0) & (flat_m == code))


def paint_clutter(dsm, material, building, posting_m: float, years_apart: float, epoch_index: int,
                  seed: int, codes, base_cells=None) -> tuple[Clutter, dict]:
    """Paint one epoch's clutter objects into ``dsm`` (in place) and return them.

    Per kind, the objects present at both dates come from a stream shared by both epochs
    (density ``D * exp(-dt / tau)``), the others from the epoch's own stream (the rest of
    ``D``). Roof objects sit on the roof's highest cell in their box plus their height
    (flush ones barely above it), cars and furniture on the ground; objects do not stack;
    trees (material tree, building 0) are never under an object. ``base_cells``: per kind
    (roof object, car, furniture) the candidate cells of the base city; the objects kept at
    both dates are placed on them (the same at both dates), then dropped where the epoch's
    maps have no place for them (a building absent at this date).
    """
    shape = dsm.shape
    p = posting_m
    kind_map = np.zeros(shape, np.uint8)
    key = np.zeros(shape, np.float32)
    centre = np.zeros(shape, bool)
    count = {}
    for g, (kind, dens, half, height) in enumerate(_GROUPS):
        keep = float(np.exp(-years_apart / PERSISTENCE_YEARS[kind]))
        cells = _cells(kind, material, building, codes)
        kept_cells = cells if base_cells is None else base_cells[g]
        objs = []
        for stream, share, where in (((seed, 35, g, 9), keep, kept_cells),
                                     ((seed, 35, g, epoch_index), 1.0 - keep, cells)):
            if share > 1e-9:
                objs += _boxes(np.random.default_rng(list(stream)), where, dens * share, p * p,
                               shape, half, height, p)
        count[kind] = 0
        for i0, i1, j0, j1, hh, kval, ci, cj, flush in objs:
            if kind == ROOF_OBJECT and building[ci, cj] == 0:
                continue  # its building is not there at this date
            if kind != ROOF_OBJECT and (building[ci, cj] != 0 or material[ci, cj] != (
                    codes["asphalt"] if kind == CAR else codes["pavement"])):
                continue
            win = dsm[i0:i1, j0:j1]
            if kind == ROOF_OBJECT:
                own = building[i0:i1, j0:j1] == building[ci, cj]
                if flush:
                    hh = FLUSH_HEIGHT_M
            else:
                own = (building[i0:i1, j0:j1] == 0) & (material[i0:i1, j0:j1] == material[ci, cj])
            free = own & (kind_map[i0:i1, j0:j1] == NO_OBJECT)
            if not free.any():
                continue
            top = float(win[free].max()) + hh
            upd = free & (win < top)
            win[upd] = np.float32(top)
            kind_map[i0:i1, j0:j1][upd] = kind
            key[i0:i1, j0:j1][upd] = np.float32(kval)
            centre[ci, cj] = True
            count[kind] += 1
    return Clutter(kind_map, key, centre), {"roof_objects": count[ROOF_OBJECT],
                                            "cars": count[CAR], "furniture": count[FURNITURE]}


def apply_building_changes(city, plan: ChangePlan, epoch: str) -> dict:
    """Remove the buildings absent at ``epoch`` from ``city`` (in place: bare soil, a cleared
    or building site) and give re-roofed buildings their new roof at the later date.
    Cells of a building covered by another (a rooftop room, a tree crown) keep the cover."""
    from saropt.scene.city import SOIL

    absent = sorted(plan.absent.get(epoch, ()))
    removed = 0
    if absent:
        gone = np.isin(city.building, absent)
        city.dsm[gone] = city.ground[gone]
        city.material[gone] = SOIL
        city.building[gone] = 0
        removed = int(gone.sum())
    rer = 0
    if epoch == plan.later and plan.reroofed:
        ids = np.fromiter(plan.reroofed, int)
        new = np.fromiter(plan.reroofed.values(), np.uint8)
        sel = np.isin(city.building, ids)
        lut = np.zeros(int(city.building.max()) + 1, np.uint8)
        lut[ids] = new
        city.material[sel] = lut[city.building[sel]]
        rer = int(sel.sum())
    return {"removed_cells": removed, "reroofed_cells": rer}


def city_at(city, plan: ChangePlan, epoch: Epoch, seed: int, *, copy: bool = True):
    """The city as it stands at ``epoch``: building changes, then that date's clutter.

    ``copy=False`` changes ``city`` itself (its DSM, material and building maps; the ground
    and the building list are shared), to save a copy of the maps.
    """
    from saropt.scene.city import ASPHALT, PAVEMENT

    codes = {"asphalt": ASPHALT, "pavement": PAVEMENT}
    # the base city's object places, before its maps change (in place or not)
    base = tuple(_cells(k, city.material, city.building, codes) for k in (ROOF_OBJECT, CAR,
                                                                          FURNITURE))
    c = replace(city, dsm=city.dsm.copy(), material=city.material.copy(),
                building=city.building.copy()) if copy else city
    stats = apply_building_changes(c, plan, epoch.name)
    clutter, counts = paint_clutter(c.dsm, c.material, c.building, c.grid.posting_m,
                                    plan.years_apart, EPOCHS.index(epoch.name), seed, codes,
                                    base_cells=base)
    c.clutter = clutter
    c.epoch = epoch
    stats.update(counts)
    log.info("city at the %s date %s (leaf %s): %s", epoch.name, epoch.date,
             "on" if epoch.leaf_on else "off", stats)
    return c, stats
