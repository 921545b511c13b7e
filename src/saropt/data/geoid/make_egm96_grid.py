"""Regenerate egm96_15_cm.npz from the EGM96 15-arc-minute grid in PROJ's GTX format.

Usage: python make_egm96_grid.py /usr/share/proj/egm96_15.gtx egm96_15_cm.npz

The GTX file (Debian package proj-data, /usr/share/proj/egm96_15.gtx) holds a 40-byte
big-endian header (lat0, lon0, dlat, dlon as float64 [deg]; rows, cols as int32) then
rows x cols float32 big-endian geoid undulations [m], south row first. We store the same
721 x 1440 nodes as centimetres (int16; |N| < 108 m), delta-coded along each row
(first column absolute), zlib-compressed by numpy: quantisation error <= 5 mm.
"""

import sys

import numpy as np

GTX_HEADER_BYTES = 40


def main(src: str, dst: str) -> None:
    raw = open(src, "rb").read()
    lat0, lon0, dlat, dlon = np.frombuffer(raw[:32], ">f8")
    rows, cols = np.frombuffer(raw[32:GTX_HEADER_BYTES], ">i4")
    grid = np.frombuffer(raw[GTX_HEADER_BYTES:], ">f4").reshape(rows, cols).astype(np.float64)
    cm = np.round(grid * 100.0).astype(np.int32)
    delta = np.diff(cm, axis=1, prepend=0).astype(np.int16)
    assert np.array_equal(np.cumsum(delta.astype(np.int32), axis=1), cm)
    np.savez_compressed(
        dst, delta_cm=delta, lat0_deg=lat0, lon0_deg=lon0, dlat_deg=dlat, dlon_deg=dlon,
        source=np.array("EGM96 15' geoid undulation grid (NGA), from Debian proj-data "
                        "9.1.1-1 /usr/share/proj/egm96_15.gtx"),
    )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
