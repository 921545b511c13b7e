"""Small real-area product files for start-up checks and dry runs: a real (hand-made)
TerraSAR-X annotation, placeholder images (only their paths are checked before a job runs),
a 1" DEM, point CSVs of one point and a LiDAR of a few points; each optional product only
when asked for."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from affine import Affine

from tests.conftest import REPO_ROOT

#: the hand-made TerraSAR-X annotation the start-up format detection reads
TSX_ANNOTATION = REPO_ROOT / "tests" / "data" / "tsx_level1product_small.xml"
#: the areas' centre and mean height (Munich) [deg, deg, m]
CENTRE = {"lon": 11.56, "lat": 48.14}
MEAN_HEIGHT_M = 570.0
#: 1 arc-second [deg]
ARCSEC = 1.0 / 3600.0


def write_products(folder: Path, *, lidar: bool = True, tie_points: bool = True,
                   check_points: bool = True, dem_key: str = "srtm",
                   vertical_datum: str | None = None, dem_declares: str | None = "egm96") -> dict:
    """Write the products of one real area under ``folder``; returns its ``products``.

    dem_declares : the datum the DEM file declares ("egm96", "ellipsoid") or None (a plain
    2-D CRS, no tag); vertical_datum : the area's ``products.dem_vertical_datum`` (None: left out).
    """
    from saropt.io.dem import write_dem
    from saropt.io.las_write import write_points as write_las
    from saropt.io.points import PointTable, write_points
    from saropt.io.raster import write_raster

    folder.mkdir(parents=True, exist_ok=True)
    products: dict = {"sar_annotation": str(TSX_ANNOTATION)}
    for key in ("sar", "optical"):
        (folder / f"{key}.tif").write_text("placeholder")
        products[key] = str(folder / f"{key}.tif")
    heights = np.full((20, 20), MEAN_HEIGHT_M - 47.0)
    tr = Affine(ARCSEC, 0, CENTRE["lon"] - 10 * ARCSEC, 0, -ARCSEC, CENTRE["lat"] + 10 * ARCSEC)
    dem = folder / "dem.tif"
    if dem_declares is None:
        write_raster(dem, heights.astype(np.float32), crs="EPSG:4326", transform=tr)
    else:
        write_dem(dem, heights, tr, vertical_datum=dem_declares)
    products[dem_key] = str(dem)
    if vertical_datum is not None:
        products["dem_vertical_datum"] = vertical_datum
    one = PointTable(np.array(["p1"]), [10.0], [20.0], [30.0], [40.0])
    for key, wanted in (("tie_points", tie_points), ("check_points", check_points)):
        if wanted:
            write_points(folder / f"{key}.csv", one)
            products[key] = str(folder / f"{key}.csv")
    if lidar:
        xyz = np.array([[691000.0, 5334000.0, 520.0], [691001.0, 5334001.0, 521.0]])
        write_las(folder / "lidar.laz", xyz, epsg=32632)
        products["lidar"] = str(folder / "lidar.laz")
    return products


def real_area(products: dict, *, rows: int = 200, cols: int = 300) -> dict:
    """A ``kind: real`` area file's content naming ``products``."""
    return {"kind": "real", "centre": dict(CENTRE), "mean_height_m": MEAN_HEIGHT_M,
            "utm_epsg": 32632, "study": {"rows": rows, "cols": cols},
            "products": dict(products)}
