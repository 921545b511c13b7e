"""The zero-Doppler range-Doppler model of a SICD image, and its check against sarpy.

Reference: NGA, "Sensor Independent Complex Data (SICD) Volume 1, Design & Implementation
Description Document" v1.3 (NGA.STND.0024-1), sections 2.4 (Grid), 2.10 (Position) and
2.11 (RMA); "Volume 3, Image Projections Description" (NGA.STND.0024-3), section 4.3 (INCA).
Structures are sarpy's ``SICDType`` (the NGA reference implementation).

Which SICD products are a zero-Doppler range-Doppler image
-----------------------------------------------------------
Exactly those formed by the range migration algorithm onto the INCA grid:

======================================  =====================================================
SICD field                              required value
======================================  =====================================================
``ImageFormation.ImageFormAlgo``        ``RMA``
``RMA.ImageType``                       ``INCA`` (imaged at closest approach)
``Grid.Type``                           ``RGZERO`` (range, zero-Doppler)
``Grid.ImagePlane``                     ``SLANT``
``RMA.INCA.TimeCAPoly``                 linear in the column coordinate over the image (its
                                        higher terms move no row by more than
                                        :data:`TIME_CA_NONLINEAR_MAX_ROWS`)
======================================  =====================================================

For them (Volume 3, 4.3), pixel (sicd_row, sicd_col) with ``xrow = (sicd_row + FirstRow -
SCPPixel.Row) * Grid.Row.SS`` and ``ycol = (sicd_col + FirstCol - SCPPixel.Col) *
Grid.Col.SS`` is the point at range ``R_CA = INCA.R_CA_SCP + xrow`` from the aperture
position ``Position.ARPPoly(t_CA)`` at the time of closest approach ``t_CA =
INCA.TimeCAPoly(ycol)``, where the point is perpendicular to the ARP velocity: the
range sphere and the zero-Doppler plane of :class:`RangeDopplerModel`, in the same
Earth-fixed frame. So, with saropt's rows along azimuth and columns along range:

- saropt column = SICD row (``near_range_m`` = R_CA of row 0, ``range_pixel_spacing_m`` =
  ``Grid.Row.SS``);
- saropt row = SICD column, in increasing time (SICD columns reversed when
  ``TimeCAPoly`` decreases along them): ``first_line_time`` = t_CA of the first row,
  ``line_interval`` = ``|TimeCAPoly[1]| * Grid.Col.SS``;
- the orbit: state vectors sampled from ``ARPPoly`` and its derivative every
  :data:`ORBIT_SPACING_S` over the collection and image times plus :data:`ORBIT_PAD_S`
  (8-point Lagrange reproduces a polynomial of degree up to 7 exactly), epoch
  ``Timeline.CollectStart``;
- ``SCPCOA.SideOfTrack`` the look side, ``RMA.INCA.FreqZero`` the wavelength (used only
  by a Doppler centroid, none here).

The Doppler centroid (``INCA.DopCentroidPoly``) and ``Grid.TimeCOAPoly`` say when each
point was seen, not where it is; SICD's own projection goes through the centre of
aperture with the hyperbolic range model of ``DRateSFPoly``, which equals the closest-
approach geometry when the COA time is the CA time and approximates it otherwise: the
reader checks the two on a grid (:func:`sicd_model_disagreement_px`). Measured on the tiny
scene's SICD (``tools/sicd_writer.py``, a constant ``DRateSFPoly``): COA = CA agrees to
4e-7 px; ``Grid.TimeCOAPoly`` moved 0.1 / 0.5 / 1.0 s from ``TimeCAPoly`` gives 0.13 /
0.64 / 1.29 px, linear in the offset as a Doppler-rate scale factor off by about 1e-4
(it varies with height, which a polynomial of the image coordinates cannot follow) would
make it. A product whose COA times lie far from closest approach (squinted spotlight) is
therefore refused by that check unless its ``DRateSFPoly`` is good to that level.

Refused (a :class:`ProductFormatError` naming the value found): polar-format images
(``PFA`` / ``RGAZIM``: each pixel has its own COA time and a non-zero range rate, no row
is an azimuth time), ``RGAZCOMP``, RMA onto ``RMAT`` / ``RMCR`` grids, ground-plane or
``XRGYCR`` / ``XCTYAT`` / ``PLANE`` grids.
"""

from __future__ import annotations

import logging

import numpy as np

from saropt.errors import InputError, OutsideValidityError, ProductFormatError
from saropt.geodesy import SPEED_OF_LIGHT, ecef_to_geodetic, geodetic_to_ecef
from saropt.sensors.orbit import Orbit
from saropt.sensors.range_doppler import RangeDopplerModel

log = logging.getLogger(__name__)

#: largest row shift the higher terms of TimeCAPoly may cause over the image [rows]
TIME_CA_NONLINEAR_MAX_ROWS = 1e-4
#: spacing of the state vectors sampled from ARPPoly [s]
ORBIT_SPACING_S = 0.5
#: state vectors sampled beyond the collection and the image's first / last line [s]
ORBIT_PAD_S = 2.0
#: fewest state vectors sampled (two 8-point Lagrange windows) [-]
ORBIT_MIN_VECTORS = 16
#: grid of the sarpy check: points per image side [-]
CHECK_GRID = 7
#: heights of the sarpy check, relative to the SCP's height [m] (the SAR RPC's fitted
#: range: -200 .. +1300 m about the area mean in config.yaml's sar_rpc)
CHECK_HEIGHTS_M = (-200.0, 0.0, 500.0, 1300.0)
#: sarpy's ground-plane tolerance in its ground_to_image iteration [m] (1e-6 m is 1e-5 px)
SARPY_G2I_TOLERANCE_M = 1e-6
#: sarpy's height tolerance in its constant-height image_to_ground [m]
SARPY_HAE_TOLERANCE_M = 1e-6


def _value(x) -> str:
    return "absent" if x is None else repr(x)


def check_zero_doppler_sicd(sicd, *, source=None) -> None:
    """Raise :class:`ProductFormatError` unless ``sicd`` is an RMA / INCA / RGZERO slant image."""
    algo = getattr(sicd.ImageFormation, "ImageFormAlgo", None)
    grid_type = getattr(sicd.Grid, "Type", None)
    plane = getattr(sicd.Grid, "ImagePlane", None)
    image_type = getattr(sicd.RMA, "ImageType", None) if sicd.RMA is not None else None
    found = (f"ImageFormation.ImageFormAlgo {_value(algo)}, Grid.Type {_value(grid_type)}, "
             f"RMA.ImageType {_value(image_type)}, Grid.ImagePlane {_value(plane)}")
    expected = ("only SICD images formed by RMA onto the INCA grid (ImageFormAlgo RMA, "
                "RMA.ImageType INCA, Grid.Type RGZERO, Grid.ImagePlane SLANT) are zero-Doppler "
                "range-Doppler images")
    if algo != "RMA":
        why = (" (polar format: each pixel has its own centre-of-aperture time and range rate)"
               if algo == "PFA" else "")
        raise ProductFormatError(f"{found}{why}; {expected}", path=source,
                                 field="ImageFormation.ImageFormAlgo")
    if image_type != "INCA" or sicd.RMA.INCA is None:
        raise ProductFormatError(f"{found}; {expected}", path=source, field="RMA.ImageType")
    if grid_type != "RGZERO":
        raise ProductFormatError(f"{found}; {expected}", path=source, field="Grid.Type")
    if plane not in (None, "SLANT"):
        raise ProductFormatError(f"{found}; {expected}", path=source, field="Grid.ImagePlane")


#: the SICD elements the zero-Doppler model, its metadata and sarpy's projection check read,
#: each required (sarpy itself refuses an ImageData without NumRows / NumCols)
_XYZ = ("X", "Y", "Z")
REQUIRED_ELEMENTS = (
    "CollectionInfo", "ImageData.FirstRow", "ImageData.FirstCol", "ImageData.SCPPixel",
    "Grid.Row.SS", "Grid.Col.SS", "RMA.INCA.TimeCAPoly", "RMA.INCA.FreqZero",
    "RMA.INCA.R_CA_SCP", "RMA.INCA.DRateSFPoly", "Timeline.CollectStart",
    "GeoData.SCP.LLH.HAE",
    *(f"{v}.{a}" for v in ("GeoData.SCP.ECF", "Grid.Row.UVectECF", "Grid.Col.UVectECF",
                           "Position.ARPPoly", "SCPCOA.ARPPos", "SCPCOA.ARPVel") for a in _XYZ))
#: corners of GeoData.ImageCorners [-]
IMAGE_CORNERS = 4


def _element(sicd, path: str, source):
    """The SICD element at the dotted ``path``; a :class:`ProductFormatError` naming it when
    it (or an element above it) is absent."""
    node = sicd
    for part in path.split("."):
        node = getattr(node, part, None)
        if node is None:
            raise ProductFormatError(f"{path} absent; expected it in a zero-Doppler (RMA / "
                                     "INCA) SICD", path=source, field=path)
    return node


def check_required_elements(sicd, source=None) -> None:
    """A :class:`ProductFormatError` naming the first absent element of
    :data:`REQUIRED_ELEMENTS`, or a GeoData.ImageCorners without four corners of Lat / Lon."""
    for path in REQUIRED_ELEMENTS:
        _element(sicd, path, source)
    corners = getattr(getattr(sicd.GeoData, "ImageCorners", None), "ICP", None) or \
        getattr(sicd.GeoData, "ImageCorners", None)
    try:
        points = list(corners) if corners is not None else []
        ok = len(points) == IMAGE_CORNERS and all(
            getattr(c, "Lat", None) is not None and getattr(c, "Lon", None) is not None
            for c in points)
    except TypeError:
        ok = False
    if not ok:
        raise ProductFormatError(f"GeoData.ImageCorners incomplete; expected {IMAGE_CORNERS} "
                                 "corners (ICP) with Lat and Lon", path=source,
                                 field="GeoData.ImageCorners")


def _sicd_seconds(sicd, source=None) -> tuple[np.datetime64, float]:
    start = np.datetime64(_element(sicd, "Timeline.CollectStart", source), "ns")
    return start, float(sicd.Timeline.CollectDuration or 0.0)


def sicd_range_doppler_model(sicd, *, source=None) -> tuple[RangeDopplerModel, bool]:
    """The zero-Doppler :class:`RangeDopplerModel` of a SICD (see the module docstring).

    Returns
    -------
    (model, flipped) : ``flipped`` is True when saropt's rows are the SICD columns in
        reverse order (``TimeCAPoly`` decreasing along the columns).
    """
    check_zero_doppler_sicd(sicd, source=source)
    check_required_elements(sicd, source)
    data, grid, inca = sicd.ImageData, sicd.Grid, sicd.RMA.INCA
    n_rows, n_cols = int(data.NumRows), int(data.NumCols)  # SICD: rows = range
    row_ss, col_ss = float(grid.Row.SS), float(grid.Col.SS)
    scp_row, scp_col = float(data.SCPPixel.Row), float(data.SCPPixel.Col)
    first_row, first_col = float(data.FirstRow or 0), float(data.FirstCol or 0)
    time_ca = np.asarray(inca.TimeCAPoly.get_array(dtype="float64"), float)
    if time_ca.size < 2 or time_ca[1] == 0:
        raise ProductFormatError(f"RMA.INCA.TimeCAPoly {time_ca.tolist()}; expected a time that "
                                 "changes along the columns", path=source, field="RMA.INCA.TimeCAPoly")
    ycol = (np.arange(n_cols) + first_col - scp_col) * col_ss
    t_ca = np.polynomial.polynomial.polyval(ycol, time_ca)
    dt_line = time_ca[1] * col_ss
    linear = t_ca[0] + np.arange(n_cols) * dt_line
    nonlinear_rows = float(np.max(np.abs(t_ca - linear)) / abs(dt_line))
    if nonlinear_rows > TIME_CA_NONLINEAR_MAX_ROWS:
        raise ProductFormatError(
            f"RMA.INCA.TimeCAPoly {time_ca.tolist()} departs from a linear time by "
            f"{nonlinear_rows:.2e} rows over the image; expected at most "
            f"{TIME_CA_NONLINEAR_MAX_ROWS} rows (rows of a range-Doppler model are evenly timed)",
            path=source, field="RMA.INCA.TimeCAPoly")
    flipped = dt_line < 0
    first_time = float(t_ca[-1] if flipped else t_ca[0])
    side = getattr(sicd.SCPCOA, "SideOfTrack", None)
    if side not in ("L", "R"):
        raise ProductFormatError(f"SCPCOA.SideOfTrack {_value(side)}; expected L or R",
                                 path=source, field="SCPCOA.SideOfTrack")
    f0 = float(inca.FreqZero)
    if not f0 > 0:
        raise ProductFormatError(f"{f0!r}; expected a positive frequency [Hz]", path=source,
                                 field="RMA.INCA.FreqZero")
    epoch, duration = _sicd_seconds(sicd, source)
    t_lo = min(0.0, float(t_ca.min())) - ORBIT_PAD_S
    t_hi = max(duration, float(t_ca.max())) + ORBIT_PAD_S
    count = max(ORBIT_MIN_VECTORS, int(np.ceil((t_hi - t_lo) / ORBIT_SPACING_S)) + 1)
    times = np.linspace(t_lo, t_hi, count)
    arp = sicd.Position.ARPPoly
    orbit = Orbit(times, arp(times), arp.derivative_eval(times, der_order=1), epoch,
                  source=None if source is None else str(source))
    try:
        model = RangeDopplerModel(
            orbit, first_line_time=first_time, line_interval=abs(dt_line), rows=n_cols,
            cols=n_rows, wavelength_m=SPEED_OF_LIGHT / f0,
            near_range_m=float(inca.R_CA_SCP) + (first_row - scp_row) * row_ss,
            range_pixel_spacing_m=row_ss, look_side="right" if side == "R" else "left")
    except (InputError, OutsideValidityError) as exc:
        raise ProductFormatError(str(exc), path=source, field="RMA.INCA") from None
    return model, flipped


def sicd_pixels(rows, cols, model: RangeDopplerModel, flipped: bool) -> np.ndarray:
    """SICD (row, col) pixel pairs (N, 2) of saropt (row, col)."""
    rows, cols = np.broadcast_arrays(np.asarray(rows, float), np.asarray(cols, float))
    sicd_col = (model.rows - 1 - rows) if flipped else rows
    return np.stack([cols.ravel(), sicd_col.ravel()], axis=1)


def sicd_model_disagreement_px(sicd, model: RangeDopplerModel, flipped: bool, *,
                               heights_m=None, grid: int = CHECK_GRID) -> dict:
    """Largest pixel distance between ``model`` and sarpy's projection of ``sicd``.

    On a ``grid`` x ``grid`` lattice over the image at each height (``heights_m`` [m above
    the ellipsoid]; default the SCP height + :data:`CHECK_HEIGHTS_M`): image to ground by
    sarpy's constant-height ``image_to_ground`` then ground to image by ``model.project``
    (``image_to_ground_px``), and ground to image by sarpy's ``ground_to_image`` of the
    model's ``localize`` (``ground_to_image_px``).
    """
    from sarpy.geometry.point_projection import ground_to_image, image_to_ground

    if heights_m is None:
        h_scp = float(sicd.GeoData.SCP.LLH.HAE)
        heights_m = [h_scp + dh for dh in CHECK_HEIGHTS_M]
    r = np.linspace(0, model.rows - 1, grid)
    c = np.linspace(0, model.cols - 1, grid)
    rr, cc = (a.ravel() for a in np.meshgrid(r, c, indexing="ij"))
    pix = sicd_pixels(rr, cc, model, flipped)
    worst_i2g = worst_g2i = 0.0
    for h in heights_m:
        ecf = image_to_ground(pix, sicd, projection_type="HAE", hae0=float(h),
                              tolerance=SARPY_HAE_TOLERANCE_M, max_iterations=50)
        lon, lat, hh = ecef_to_geodetic(ecf[:, 0], ecf[:, 1], ecf[:, 2])
        pr, pc = model.project(lon, lat, hh)
        worst_i2g = max(worst_i2g, float(np.max(np.hypot(pr - rr, pc - cc))))
        lon, lat = model.localize(rr, cc, h)
        ecf = np.stack(geodetic_to_ecef(lon, lat, np.full(rr.shape, float(h))), axis=1)
        img, _, _ = ground_to_image(ecf, sicd, tolerance=SARPY_G2I_TOLERANCE_M, max_iterations=50)
        worst_g2i = max(worst_g2i, float(np.max(np.hypot(img[:, 0] - pix[:, 0],
                                                         img[:, 1] - pix[:, 1]))))
    return {"image_to_ground_px": worst_i2g, "ground_to_image_px": worst_g2i,
            "points": int(rr.size * len(heights_m)),
            "heights_m": [float(h) for h in heights_m]}
