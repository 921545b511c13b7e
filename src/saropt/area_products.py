"""Which products a real study area brings, and what the workflow does without the optional
ones (issue 18 items 3-5).

A ``kind: real`` area needs a SAR product, an optical image with RPCs and a DEM
(``products.srtm``, or its alias ``products.dem``: any GeoTIFF / .hgt DEM with a declared
vertical datum, ``products.dem_vertical_datum``). The rest is optional, with these fallbacks:

- no ``lidar``: tie-point and check-point heights come from the DEM (an
  ``adjustment.height_source: lidar`` resolves to ``srtm`` for that area, with a logged
  note); there is no evaluation stage (Tables 5-6 "not measured (no LiDAR)").
- no ``tie_points``: the automatic tie points alone (``adjustment.auto_tie_points``); too
  few reliable ones stop the adjustment with :class:`~saropt.errors.TiePointError`.
- no ``check_points``: Table 4 is not measured for that area.

Synthetic areas generate every product. :func:`resolve_products` and
:func:`check_product_files` run at start-up (:func:`saropt.config.load_area`), so a missing
or unreadable product stops the run before its first job, naming the file and the key.
"""

from __future__ import annotations

import logging
import os
from typing import Any

from saropt.errors import ConfigError, InputError

log = logging.getLogger(__name__)

#: the products a real area must have (the DEM under either of DEM_KEYS)
REQUIRED_PRODUCTS = ("sar_annotation", "optical")
#: the products a real area may leave out
OPTIONAL_PRODUCTS = ("lidar", "tie_points", "check_points")
#: the keys that name the DEM: ``srtm`` and its alias ``dem``
DEM_KEYS = ("srtm", "dem")
#: the key that declares the DEM's vertical datum, and its value where neither the key nor
#: the file says (SRTM's datum)
DEM_DATUM_KEY = "dem_vertical_datum"
DEFAULT_DEM_DATUM = "egm96"
#: why each table is not measured without a product: {product: {table id: reason}}
NOT_MEASURED = {
    "lidar": {"table5": "not measured (no LiDAR)", "table6": "not measured (no LiDAR)"},
    "check_points": {"table4": "not measured (no check points)"},
}


#: a LiDAR whose heights all lie farther than this from the area's mean_height_m, and a DEM
#: whose median does, are of another place or datum (ellipsoid / geoid differ by < 110 m) [m]
HEIGHT_PLAUSIBLE_M = 300.0
#: a LiDAR whose header bounds lie farther than this from the area's centre is of another
#: place [m]
LIDAR_REACH_M = 20_000.0
#: samples per side of the study footprint for the DEM's coverage at start-up [-], and the
#: share of the covered samples that must hold a valid height [-]
FOOTPRINT_SAMPLES = 21
MIN_DEM_VALID = 0.5
#: DEM band units read as metres; any other declared unit is refused
METRE_UNITS = ("", "m", "metre", "metres", "meter", "meters")


def is_real(area: dict[str, Any]) -> bool:
    return area.get("kind") == "real"


def has_product(area: dict[str, Any], key: str) -> bool:
    """True when the area has product ``key`` (a synthetic area generates every one)."""
    if not is_real(area):
        return True
    return (area.get("products") or {}).get(key) is not None


def resolve_products(area: dict[str, Any], *, source: str | os.PathLike = "area") -> dict:
    """Map the DEM alias ``products.dem`` onto ``products.srtm`` in place; returns ``area``.

    Raises :class:`ConfigError` when both or neither are given, or a required product is
    missing (the schema says the same; this names the key for a dictionary that skipped it).
    """
    if not is_real(area):
        return area
    products = area.setdefault("products", {})
    given = [k for k in DEM_KEYS if products.get(k) is not None]
    if len(given) == 2:
        raise ConfigError("both products.srtm and products.dem name a DEM; expected one of them",
                          path=source, field="products.dem")
    if not given:
        raise ConfigError("missing; a real area needs a DEM (products.srtm or products.dem: a "
                          "GeoTIFF / .hgt, vertical datum declared)", path=source,
                          field="products.srtm")
    if given == ["dem"]:
        products["srtm"] = products.pop("dem")
    for key in REQUIRED_PRODUCTS:
        if products.get(key) is None:
            raise ConfigError("missing; a real area needs it", path=source, field=f"products.{key}")
    return area


def dem_vertical_datum(area: dict[str, Any], *, source: str | os.PathLike = "area") -> str:
    """The vertical datum of a real area's DEM: ``products.dem_vertical_datum``, else what the
    file declares (:func:`saropt.io.dem.declared_vertical_datum`), else EGM96 (SRTM's), with
    a logged note."""
    from saropt.io.dem import declared_vertical_datum

    products = area["products"]
    if products.get(DEM_DATUM_KEY) is not None:
        return str(products[DEM_DATUM_KEY])
    try:
        declared = declared_vertical_datum(products["srtm"])
    except InputError as exc:
        raise ConfigError(exc.reason, path=source, field="products.srtm") from None
    if declared is None:
        log.warning("%s: the DEM %s declares no vertical datum: %s assumed (SRTM's); set "
                    "products.%s to say otherwise", source, products["srtm"], DEFAULT_DEM_DATUM,
                    DEM_DATUM_KEY)
        return DEFAULT_DEM_DATUM
    return declared


def check_product_files(area: dict[str, Any], *, source: str | os.PathLike = "area") -> None:
    """Raise :class:`ConfigError` naming the key when a real area's optional product or DEM
    cannot be read: a point CSV that does not parse or holds no point, a LiDAR whose header
    does not read, a DEM with no CRS or a datum (EGM2008) whose geoid grid is not installed.
    The paths exist (:func:`saropt.config_checks.check_product_paths` ran first). Fills
    ``products.dem_vertical_datum`` with the datum resolved (:func:`dem_vertical_datum`)."""
    if not is_real(area):
        return
    products = area["products"]
    from saropt.io.points import read_points

    sar_shape = _annotated_sar_shape(products)
    for key in ("tie_points", "check_points"):
        if products.get(key) is None:
            continue
        try:
            n = len(read_points(products[key], sar_shape=sar_shape))
        except InputError as exc:
            raise ConfigError(str(exc), path=source, field=f"products.{key}") from None
        if n == 0:
            raise ConfigError(f"{products[key]} holds no point (a header only); expected at "
                              f"least one row, or leave products.{key} out", path=source,
                              field=f"products.{key}")
    if products.get("lidar") is not None:
        import laspy

        try:
            with laspy.open(products["lidar"]) as las:
                header = las.header
                count = int(header.point_count)
        except Exception as exc:
            raise ConfigError(f"cannot read the LiDAR {products['lidar']} ({exc}); expected "
                              "a LAS / LAZ file", path=source, field="products.lidar") from None
        z_lo, z_hi = float(header.mins[2]), float(header.maxs[2])
        if count == 0:
            raise ConfigError(f"the LiDAR {products['lidar']} holds no point (its header says "
                              "0); expected a point cloud of the study area, or leave "
                              "products.lidar out", path=source, field="products.lidar")
        _check_lidar_place(area, products["lidar"], header, source)
        _check_heights(area, f"the LiDAR {products['lidar']}", z_lo, z_hi, source,
                       "products.lidar")
    _check_dem_content(area, products["srtm"], source)
    _check_dem_footprint(area, products["srtm"], source)
    datum = products[DEM_DATUM_KEY] = dem_vertical_datum(area, source=source)
    if datum == "egm2008":
        from saropt.geoid_proj import find_proj_grid, proj_undulation

        if find_proj_grid("egm2008") is None:
            try:
                proj_undulation("egm2008", 0.0, 0.0)
            except InputError as exc:
                raise ConfigError(exc.reason, path=source,
                                  field=f"products.{DEM_DATUM_KEY}") from None


def _annotated_sar_shape(products) -> tuple[int, int] | None:
    """(rows, cols) of the SAR image as its annotation gives them (the model's orientation,
    the frame of the point files' sar_row / sar_col), None when it cannot be read here (the
    format check, :func:`saropt.config_checks.check_sar_product`, reports why)."""
    from saropt.errors import SaroptError
    from saropt.io.sar_products import read_sar_product
    from saropt.io.sicd import SICD_NITF, SICD_XML, detect_sar_format, read_sicd

    annotation = products.get("sar_annotation")
    if annotation is None:
        return None
    try:
        if detect_sar_format(annotation) in (SICD_NITF, SICD_XML):
            model, _ = read_sicd(annotation, check=False)
        else:
            model, _ = read_sar_product(annotation)
    except (SaroptError, OSError):
        return None
    return int(model.rows), int(model.cols)


def _check_heights(area, what: str, z_lo: float, z_hi: float, source, field: str) -> None:
    """Refuse heights [z_lo, z_hi] [m] that nowhere come within HEIGHT_PLAUSIBLE_M of the
    area's ``mean_height_m`` (when the area gives one)."""
    mean = area.get("mean_height_m")
    if mean is None:
        return
    if z_hi < mean - HEIGHT_PLAUSIBLE_M or z_lo > mean + HEIGHT_PLAUSIBLE_M:
        raise ConfigError(f"{what} has heights {z_lo:.1f} .. {z_hi:.1f} m, none within "
                          f"{HEIGHT_PLAUSIBLE_M:.0f} m of mean_height_m {mean} m; expected "
                          "heights of the study area above the WGS84 ellipsoid (another "
                          "place, another unit, or every z zero?)", path=source, field=field)


def _check_lidar_place(area, path, header, source) -> None:
    """Refuse a ``lidar_crs`` that contradicts the CRS the file declares, and a LiDAR whose
    header bounds lie farther than LIDAR_REACH_M from the area's centre."""
    import pyproj

    declared = None
    try:
        declared = header.parse_crs()
    except Exception:  # noqa: BLE001 (a broken record: lidar_crs must name it; read later)
        declared = None
    given = area.get("lidar_crs")
    if given is not None and declared is not None:
        wanted = pyproj.CRS.from_user_input(given)
        if not wanted.equals(declared, ignore_axis_order=True):
            raise ConfigError(f"lidar_crs {given} ({wanted.name}) contradicts the CRS that "
                              f"{path} declares ({declared.name}); expected lidar_crs only for "
                              "a file that declares none (or the same CRS)", path=source,
                              field="lidar_crs")
    crs = declared if declared is not None else (
        pyproj.CRS.from_user_input(given) if given is not None else None)
    centre = area.get("centre")
    if crs is None or not centre or not crs.is_projected:
        return
    x, y = pyproj.Transformer.from_crs(4326, crs, always_xy=True).transform(
        float(centre["lon"]), float(centre["lat"]))
    dx = max(float(header.mins[0]) - x, 0.0, x - float(header.maxs[0]))
    dy = max(float(header.mins[1]) - y, 0.0, y - float(header.maxs[1]))
    if (dx * dx + dy * dy) ** 0.5 > LIDAR_REACH_M:
        raise ConfigError(f"the LiDAR {path} lies {((dx * dx + dy * dy) ** 0.5) / 1000:.0f} km "
                          f"from the area's centre ({centre['lon']}, {centre['lat']}); expected "
                          "a point cloud of the study area (its header bounds, in "
                          f"{crs.name}, within {LIDAR_REACH_M / 1000:.0f} km)", path=source,
                          field="products.lidar")


def _check_dem_footprint(area, dem_path, source) -> None:
    """Refuse a DEM that does not reach the study footprint (a square of the study's larger
    side around ``centre``, at the 1 m preprocessing grid), or holds voids over most of it;
    "outside the DEM" and "void" are told apart. Partial coverage is left to the tile
    layout's check, which knows the footprint exactly."""
    import numpy as np
    import pyproj

    from saropt.io.dem import read_dem, sample_dem

    centre, study = area.get("centre"), area.get("study") or {}
    if not centre:
        return
    half = 0.5 * max(float(study.get("rows", 1000)), float(study.get("cols", 1500)))
    utm = pyproj.CRS.from_user_input(area["utm_epsg"]) if area.get("utm_epsg") else None
    if utm is None:
        return
    to_utm = pyproj.Transformer.from_crs(4326, utm, always_xy=True)
    x0, y0 = to_utm.transform(float(centre["lon"]), float(centre["lat"]))
    g = np.linspace(-half, half, FOOTPRINT_SAMPLES)
    xx, yy = np.meshgrid(x0 + g, y0 + g)
    lon, lat = pyproj.Transformer.from_crs(utm, 4326, always_xy=True).transform(xx, yy)
    dem = read_dem(dem_path, vertical_datum="ellipsoid")  # coverage only: no datum needed
    h = sample_dem(dem, lon, lat)
    # posts exist there (a void sample is NaN inside the post grid): outside = beyond them
    rows, cols = dem.heights.shape
    if dem.crs.is_geographic:
        px, py = np.asarray(lon), np.asarray(lat)
    else:
        px, py = pyproj.Transformer.from_crs(4326, dem.crs, always_xy=True).transform(lon, lat)
    u, v = ~dem.transform @ (np.asarray(px), np.asarray(py))
    inside = (u >= 0.5) & (u <= cols - 0.5) & (v >= 0.5) & (v <= rows - 0.5)
    covered = float(np.mean(inside))
    valid = float(np.mean(np.isfinite(h) & inside))
    if covered == 0.0:
        raise ConfigError(f"the DEM {dem_path} does not reach the study footprint (covers 0 % "
                          f"of the {2 * half:.0f} m square around the centre "
                          f"{centre['lon']}, {centre['lat']}); expected a DEM of the study area",
                          path=source, field="products.srtm")
    if valid < MIN_DEM_VALID * covered:
        raise ConfigError(f"the DEM {dem_path} holds voids over {100 * (covered - valid):.0f} % "
                          f"of the study footprint (it reaches {100 * covered:.0f} %, valid "
                          f"heights on {100 * valid:.0f} %); expected valid heights over most "
                          "of it (fill the voids, e.g. gdal_fillnodata.py)", path=source,
                          field="products.srtm")


def _check_dem_content(area, dem_path, source) -> None:
    """Refuse a DEM that holds no valid height, declares a unit other than metres, or whose
    median height is far from the area's ``mean_height_m``."""
    import numpy as np
    import rasterio

    field = "products.srtm"
    try:
        with rasterio.open(dem_path) as src:
            unit = (src.units[0] or "").strip().lower() if src.units else ""
            z = src.read(1, masked=True).astype(np.float64).filled(np.nan)
    except Exception as exc:
        raise ConfigError(f"cannot read the DEM {dem_path} ({exc})", path=source,
                          field=field) from None
    if unit not in METRE_UNITS:
        raise ConfigError(f"the DEM {dem_path} declares its heights in {unit!r}; expected "
                          "metres (convert it, e.g. gdal_calc.py, and set the band unit to m)",
                          path=source, field=field)
    ok = np.isfinite(z) & (z > -1000.0)  # SRTM voids (-32768) written without a nodata
    if not ok.any():
        raise ConfigError(f"the DEM {dem_path} holds no valid height (every post is nodata "
                          "or void); expected heights over the study area", path=source,
                          field=field)
    median = float(np.median(z[ok]))
    _check_heights(area, f"the DEM {dem_path}", median, median, source, field)


def check_tie_point_sources(area: dict[str, Any], adjustment: dict[str, Any], *,
                            source: str | os.PathLike = "area") -> None:
    """Raise when an area would have no tie points at all: no ``products.tie_points`` and
    ``adjustment.auto_tie_points`` off."""
    if not has_product(area, "tie_points") and not adjustment.get("auto_tie_points"):
        raise ConfigError("the area has no products.tie_points and adjustment.auto_tie_points "
                          "is false: no tie points to adjust the optical RPC with; expected "
                          "a tie point CSV or auto_tie_points: true", path=source,
                          field="products.tie_points")


def resolve_height_source(requested: str, surfaces, *, area_name: str = "") -> str:
    """The adjustment's height source for an area: ``requested`` (``adjustment.height_source``)
    where its surface is there; ``lidar`` without a LiDAR falls back to ``srtm`` (else the
    mean height), with a logged note. ``surfaces``: the names present (``lidar``, ``srtm``)."""
    if requested != "lidar" or "lidar" in surfaces:
        return requested
    fallback = "srtm" if "srtm" in surfaces else "mean"
    log.info("%sno LiDAR: tie-point heights from %s instead of adjustment.height_source: lidar",
             f"{area_name}: " if area_name else "", fallback)
    return fallback


def inputs_summary(area: dict[str, Any]) -> dict[str, Any]:
    """The ``inputs`` and ``not_measured`` entries of an area's summary.json: which optional
    products it has, and why a table is not measured (``{table id: reason}``)."""
    present = {key: has_product(area, key) for key in OPTIONAL_PRODUCTS}
    not_measured: dict[str, str] = {}
    for key, tables in NOT_MEASURED.items():
        if not present[key]:
            not_measured.update(tables)
    return {"inputs": present, "not_measured": not_measured}
