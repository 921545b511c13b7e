"""Procedural city: seeding, heights, materials (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.config import load_area
from saropt.scene import city as C
from saropt.scene import epochs as L
from saropt.scene.geometry import GridSpec

from tests.conftest import REPO_ROOT

#: terrain relief under one flat-topped car or kiosk (4.4 m of ground at up to ~4 %) [m]
OBJECT_GROUND_TOL_M = 0.25

SCHEMA = REPO_ROOT / "workflow" / "schemas" / "area.schema.yaml"


@pytest.fixture(scope="module")
def recipe():
    return load_area(REPO_ROOT / "config" / "areas" / "tiny.yaml", SCHEMA)["city"]


GRID = GridSpec(691000.0, 5334000.0, 0.5, (400, 600), 32632)


def test_same_seed_same_city_different_seed_different_city(recipe):
    a = C.generate_city(recipe, GRID, 570.0, 1)
    b = C.generate_city(recipe, GRID, 570.0, 1)
    c = C.generate_city(recipe, GRID, 570.0, 2)
    assert np.array_equal(a.dsm, b.dsm) and np.array_equal(a.material, b.material)
    assert not np.array_equal(a.dsm, c.dsm)
    assert np.mean(np.abs(a.dsm - c.dsm) > 1.0) > 0.05


def test_heights_materials_and_buildings(recipe):
    base = C.generate_city(recipe, GRID, 570.0, 3)
    eps = L.epochs("2015-03-22T05:25:00Z", "2012-07-12T09:45:00Z", 48.14)
    city, _ = L.city_at(base, L.plan_changes(base, eps, 3), eps["sar"], 3)
    ndsm = city.dsm - city.ground
    hmin, hmax = recipe["building_height_m"]
    on_roof = city.building > 0
    assert on_roof.mean() > 0.1
    # eaves within the recipe's range; gables add at most tan(35 deg) * half depth (8 m),
    # roof objects (chimneys, vents) at most their largest height
    assert ndsm[on_roof].max() <= hmax + 8.0 + L.ROOF_OBJECT_HEIGHT_M[1] + 1e-3
    assert np.percentile(ndsm[on_roof], 5) >= hmin - 1.0
    # ground where there is no building, tree or clutter object (cars, street furniture)
    lat = city.clutter
    bare = (~on_roof) & (city.material != C.TREE) & (city.material != C.WATER)
    assert np.abs(ndsm[bare & (lat.kind == L.NO_OBJECT)]).max() < 1e-4
    # cars and street furniture stand on the ground, within their height ranges
    for kind, (lo, hi) in ((L.CAR, L.CAR_HEIGHT_M), (L.FURNITURE, L.FURNITURE_HEIGHT_M)):
        sel = bare & (lat.kind == kind)
        assert sel.any()
        assert ndsm[sel].min() >= lo - OBJECT_GROUND_TOL_M
        assert ndsm[sel].max() <= hi + OBJECT_GROUND_TOL_M
    # terrain around the mean height, gently
    assert abs(float(np.mean(city.ground)) - 570.0) < 5.0
    codes = set(np.unique(city.material))
    assert {C.ASPHALT, C.GRASS, C.TREE}.issubset(codes)
    assert codes & {C.ROOF_TILE, C.ROOF_FLAT}
    kinds = {b["kind"] for b in city.buildings}
    assert "tower" in kinds and "hall" in kinds
