"""Write a saropt zero-Doppler SAR image as a SICD (NITF, or the SICD XML alone), with sarpy.

A test and tooling helper, not part of the pipeline: it turns the synthetic scene's SAR
(``results/{area}/scene/sar.xml`` + ``sar.tif``) into the product a Capella / Umbra user
brings, so a ``kind: real`` area can be run on it and compared with the synthetic path
(``tests/workflow/test_sicd_area.py``). The geometry is the rigorous one of the scene, i.e.
of the :class:`~saropt.sensors.range_doppler.RangeDopplerModel`, written the way
:mod:`saropt.io.sicd` reads it back (SICD Volume 1, "Design & Implementation Description
Document" v1.3, sections 2.4 Grid, 2.10 Position, 2.11 RMA / INCA; NGA.STND.0024-3
"Image Projections Description", section 4 INCA):

- ``Grid.Type`` RGZERO, ``ImageFormation.ImageFormAlgo`` RMA, ``RMA.ImageType`` INCA;
- SICD rows are saropt columns (slant range, ``Row.SS`` = the model's range spacing,
  ``RMA.INCA.R_CA_SCP`` the range of the SCP pixel's row) and SICD columns saropt rows
  (``RMA.INCA.TimeCAPoly`` = the linear zero-Doppler time of the column coordinate);
- ``Position.ARPPoly`` is a degree-:data:`ARP_DEGREE` least-squares fit to the model's
  orbit over the image time plus :data:`ARP_PAD_S` on each side (the residual is logged);
- ``Grid.TimeCOAPoly`` equals ``TimeCAPoly`` (``DopCentroidPoly`` 0): the centre of
  aperture is at closest approach, so SICD's own R/Rdot projection is zero-Doppler;
  ``DRateSFPoly`` is the Doppler-rate scale factor of the orbit at the SCP.

Usage::

    python3 tools/sicd_writer.py results/tiny/scene/sar.xml results/tiny/scene/sar.tif \\
        sicd/tiny_sar.nitf [--seed 7] [--xml]
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

from saropt.geodesy import SPEED_OF_LIGHT, geodetic_to_ecef
from saropt.io.atomic import atomic_path
from saropt.io.raster import read_raster, write_raster
from saropt.io.terrasarx import read_tsx_annotation
from saropt.sensors.orbit import to_datetime64
from saropt.sensors.range_doppler import RangeDopplerModel

log = logging.getLogger(__name__)

#: degree of the ARP position polynomial fitted to the orbit [-]
ARP_DEGREE = 5
#: orbit span fitted beyond the image's first and last line [s]
ARP_PAD_S = 1.0
#: orbit samples per second in the ARP fit [1/s]
ARP_SAMPLES_PER_S = 20.0


def _arp_poly(model: RangeDopplerModel, t0: float, t1: float):
    """Least-squares polynomials X(t), Y(t), Z(t) [m], t [s from t0 - ARP_PAD_S]."""
    start = t0 - ARP_PAD_S
    t = np.linspace(start, t1 + ARP_PAD_S, int((t1 - t0 + 2 * ARP_PAD_S) * ARP_SAMPLES_PER_S) + 1)
    pos = model.orbit.position(t)
    coefs = [np.polynomial.polynomial.polyfit(t - start, pos[:, k], ARP_DEGREE) for k in range(3)]
    fit = np.stack([np.polynomial.polynomial.polyval(t - start, c) for c in coefs], axis=1)
    log.info("ARPPoly degree %d fitted to %d orbit samples: max residual %.2e m", ARP_DEGREE,
             t.size, float(np.abs(fit - pos).max()))
    return start, coefs


def sicd_structure(model: RangeDopplerModel, *, scp_height_m: float, core_name: str = "saropt",
                   polarisation: str = "HH", reverse_columns: bool = False):
    """The ``SICDType`` of a zero-Doppler slant-range model (see the module docstring);
    ``reverse_columns``: SICD column 0 is the model's last row (TimeCAPoly decreasing)."""
    from sarpy.io.complex.sicd_elements import blocks as B
    from sarpy.io.complex.sicd_elements.CollectionInfo import CollectionInfoType, RadarModeType
    from sarpy.io.complex.sicd_elements.GeoData import GeoDataType, SCPType
    from sarpy.io.complex.sicd_elements.Grid import DirParamType, GridType, WgtTypeType
    from sarpy.io.complex.sicd_elements.ImageCreation import ImageCreationType
    from sarpy.io.complex.sicd_elements.ImageData import ImageDataType
    from sarpy.io.complex.sicd_elements.ImageFormation import ImageFormationType, RcvChanProcType
    from sarpy.io.complex.sicd_elements.Position import PositionType
    from sarpy.io.complex.sicd_elements.Radiometric import RadiometricType
    from sarpy.io.complex.sicd_elements.RadarCollection import (
        AreaType,
        ChanParametersType,
        RadarCollectionType,
        WaveformParametersType,
    )
    from sarpy.io.complex.sicd_elements.RMA import INCAType, RMAType
    from sarpy.io.complex.sicd_elements.SICD import SICDType
    from sarpy.io.complex.sicd_elements.Timeline import IPPSetType, TimelineType

    if model.ground_range is not None or model.doppler_centroid is not None:
        raise ValueError("only a zero-Doppler slant-range model maps to a SICD RGZERO / INCA grid")
    rows, cols = model.shape
    assert model.near_range_m is not None and model.range_pixel_spacing_m is not None
    t_first, t_last = sorted((model.first_line_time, float(model.azimuth_time(rows - 1))))
    start, arp = _arp_poly(model, t_first, t_last)
    duration = t_last - t_first + 2 * ARP_PAD_S
    collect_start = to_datetime64(start, model.orbit.epoch).astype("datetime64[us]")
    # the microsecond rounding of CollectStart shifts every SICD time by at most 0.5 us:
    # the polynomials are written relative to the rounded start
    shift = float((collect_start.astype("datetime64[ns]") - to_datetime64(start, model.orbit.epoch))
                  / np.timedelta64(1, "ns")) * 1e-9
    arp = [np.polynomial.polynomial.Polynomial(c).convert().coef for c in arp]
    arp = [_shift_poly(c, shift) for c in arp]
    scp_row, scp_col = rows // 2, cols // 2  # saropt (row, col) of the SCP pixel
    lon, lat = model.localize(scp_row, scp_col, scp_height_m)
    scp_ecf = np.array(geodetic_to_ecef(lon, lat, scp_height_m), float).ravel()
    t_scp = float(model.azimuth_time(scp_row)) - start - shift  # s from CollectStart
    r_scp = model.near_range_m + scp_col * model.range_pixel_spacing_m
    state = model.orbit.state(float(model.azimuth_time(scp_row)))
    pos, vel, acc = (np.asarray(a, float).ravel() for a in (state.position, state.velocity,
                                                          state.acceleration))
    speed = float(np.linalg.norm(vel))
    # R(t)^2 = R_CA^2 + DRSF |V|^2 dt^2 to second order: DRSF = (|V|^2 + (S - T).A) / |V|^2
    drsf = (speed ** 2 + float(np.dot(pos - scp_ecf, acc))) / speed ** 2
    # SICD's INCA convention (the validity check of sarpy): DRSF = 1 / |TimeCAPoly[1] |V||
    col_ss = drsf * speed * abs(model.line_interval)
    time_ca = [t_scp, (-1 if reverse_columns else 1) * model.line_interval / col_ss]
    sicd_scp_col = rows - 1 - scp_row if reverse_columns else scp_row
    f0 = SPEED_OF_LIGHT / model.wavelength_m
    bw_row = SPEED_OF_LIGHT / (2.0 * model.range_pixel_spacing_m)  # Nyquist [Hz]
    k_bw_row = 2.0 * bw_row / SPEED_OF_LIGHT  # [cycles/m]
    sicd = SICDType(
        CollectionInfo=CollectionInfoType(
            CollectorName="SAROPT", CoreName=core_name, CollectType="MONOSTATIC",
            RadarMode=RadarModeType(ModeType="STRIPMAP"), Classification="UNCLASSIFIED"),
        ImageCreation=ImageCreationType(Application="saropt tools/sicd_writer.py"),
        ImageData=ImageDataType(
            PixelType="RE32F_IM32F", NumRows=cols, NumCols=rows, FirstRow=0, FirstCol=0,
            FullImage=(cols, rows), SCPPixel=(scp_col, sicd_scp_col)),
        GeoData=GeoDataType(SCP=SCPType(ECF=scp_ecf)),
        Grid=GridType(
            ImagePlane="SLANT", Type="RGZERO",
            TimeCOAPoly=B.Poly2DType(Coefs=[time_ca]),
            Row=DirParamType(SS=model.range_pixel_spacing_m, Sgn=-1, KCtr=2.0 * f0 / SPEED_OF_LIGHT,
                             ImpRespBW=k_bw_row, DeltaK1=-0.5 * k_bw_row, DeltaK2=0.5 * k_bw_row,
                             DeltaKCOAPoly=[[0.0]], WgtType=WgtTypeType(WindowName="UNIFORM")),
            Col=DirParamType(SS=col_ss, Sgn=-1, KCtr=0.0, ImpRespBW=1.0 / col_ss,
                             DeltaK1=-0.5 / col_ss, DeltaK2=0.5 / col_ss, DeltaKCOAPoly=[[0.0]],
                             WgtType=WgtTypeType(WindowName="UNIFORM"))),
        Timeline=TimelineType(
            CollectStart=collect_start, CollectDuration=duration,
            IPP=[IPPSetType(TStart=0, TEnd=duration, IPPStart=0,
                            IPPEnd=int(round(duration / abs(model.line_interval))) - 1,
                            IPPPoly=[0.0, 1.0 / abs(model.line_interval)], index=1)]),
        Position=PositionType(ARPPoly=B.XYZPolyType(X=arp[0], Y=arp[1], Z=arp[2])),
        RadarCollection=RadarCollectionType(
            TxFrequency=(f0 - 0.5 * bw_row, f0 + 0.5 * bw_row), TxPolarization=polarisation[0],
            Waveform=[WaveformParametersType(TxRFBandwidth=bw_row, TxFreqStart=f0 - 0.5 * bw_row,
                                             index=1)],
            RcvChannels=[ChanParametersType(TxRcvPolarization=f"{polarisation[0]}:{polarisation[-1]}",
                                            index=1)]),
        ImageFormation=ImageFormationType(
            RcvChanProc=RcvChanProcType(NumChanProc=1, ChanIndices=[1]),
            TxRcvPolarizationProc=f"{polarisation[0]}:{polarisation[-1]}",
            TStartProc=0.0, TEndProc=duration, TxFrequencyProc=(f0 - 0.5 * bw_row, f0 + 0.5 * bw_row),
            ImageFormAlgo="RMA", STBeamComp="NO", ImageBeamComp="NO", AzAutofocus="NO",
            RgAutofocus="NO"),
        RMA=RMAType(RMAlgoType="OMEGA_K", ImageType="INCA", INCA=INCAType(
            TimeCAPoly=time_ca, R_CA_SCP=r_scp, FreqZero=f0, DRateSFPoly=[[drsf]],
            DopCentroidPoly=[[0.0]], DopCentroidCOA=True)),
        # the pixels are the scene's amplitude DN: beta0 = |s|^2 (uncalibrated)
        Radiometric=RadiometricType(BetaZeroSFPoly=[[1.0]]),
    )
    sicd.SCPCOA = None
    sicd.derive()
    sicd.define_geo_image_corners()
    corners = [[c.Lat, c.Lon, scp_height_m] for c in sicd.GeoData.ImageCorners]
    sicd.RadarCollection.Area = AreaType(Corner=corners)  # the collected area: the image
    if not sicd.is_valid(recursive=True):
        log.warning("sarpy finds the SICD structure not valid (see its log above)")
    if sicd.SCPCOA.SideOfTrack != model.look_side[0].upper():
        raise ValueError(f"the SICD's derived side of track {sicd.SCPCOA.SideOfTrack} is not the "
                         f"model's look side {model.look_side}")
    return sicd


def _shift_poly(coef: np.ndarray, shift: float) -> np.ndarray:
    """Coefficients of p(t + shift) (increasing powers)."""
    p = np.polynomial.polynomial.Polynomial(coef)
    return (p(np.polynomial.polynomial.Polynomial([shift, 1.0]))).coef


def complex_pixels(amplitude: np.ndarray, seed: int) -> np.ndarray:
    """Complex pixels of an amplitude image with a seeded uniform random phase (complex64):
    ``|s|`` is the amplitude to float32 rounding."""
    phase = np.random.default_rng(seed).uniform(-np.pi, np.pi, amplitude.shape)
    return (amplitude * np.exp(1j * phase)).astype(np.complex64)


def write_sicd(path, model: RangeDopplerModel, amplitude: np.ndarray, *, scp_height_m: float,
               seed: int = 0, xml: bool = False, core_name: str = "saropt",
               reverse_columns: bool = False) -> None:
    """Write ``amplitude`` ((rows, cols) in saropt's orientation: azimuth, range) with ``model``
    as a SICD NITF at ``path``, or (``xml``) as the SICD XML at ``path`` with the complex
    pixels as a GeoTIFF beside it (``path`` with suffix ``.tif``, SICD orientation: rows
    along range), atomically."""
    from sarpy.io.complex.sicd import SICDWriter

    if tuple(amplitude.shape) != tuple(model.shape):
        raise ValueError(f"image {amplitude.shape} px, model {model.shape} px")
    sicd = sicd_structure(model, scp_height_m=scp_height_m, core_name=core_name,
                          reverse_columns=reverse_columns)
    pixels = complex_pixels(np.asarray(amplitude, np.float64), seed)
    if reverse_columns:
        pixels = pixels[::-1]
    path = Path(path)
    if xml:
        with atomic_path(path) as tmp:
            Path(tmp).write_text(sicd.to_xml_string(check_validity=True))
        write_raster(path.with_suffix(".tif"), np.ascontiguousarray(pixels.T))
        return
    with atomic_path(path) as tmp:
        with SICDWriter(str(tmp), sicd, check_existence=False) as writer:
            writer.write_chip(np.ascontiguousarray(pixels.T), start_indices=(0, 0))
    log.info("wrote SICD %s (%d x %d SICD rows x cols)", path, *pixels.T.shape)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("annotation", help="TerraSAR-X annotation of the model (scene/sar.xml)")
    ap.add_argument("image", help="the SAR amplitude GeoTIFF (scene/sar.tif)")
    ap.add_argument("output", help="the SICD NITF (or XML with --xml) to write")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random phase")
    ap.add_argument("--xml", action="store_true", help="SICD XML + complex GeoTIFF beside it")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    model, meta = read_tsx_annotation(args.annotation)
    amplitude, _ = read_raster(args.image)
    write_sicd(args.output, model, amplitude, scp_height_m=float(meta["scene_average_height_m"]),
               seed=args.seed, xml=args.xml, core_name=str(meta.get("scene_id") or "saropt"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
