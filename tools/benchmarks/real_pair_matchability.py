"""Window matchability (saropt.matchability) of the real co-registered SAR-optical pairs.

    python tools/benchmarks/real_pair_matchability.py [--data ../shared/data] [--json out.json]

Pairs (../shared/data/sar_optical, see ../shared/data/README.md):

- ``spacenet6_rotterdam``: Capella X-band quad-pol SAR in dB (``sar_masked.tif``, 4 bands,
  rows above about 76 NaN) against WorldView-2 RGB (``rgb_unmasked.tif``, grey = mean of the
  3 bands); 200 x 200 px at 4.5 m. Two SAR images: band 1 alone, and the mean of the 4 dB
  bands. Mask: pixels finite in every SAR band (the file declares no nodata value).
- ``s1s2_volkov``: six Sentinel-1 VH / Sentinel-2 RGB pairs, 1024 x 1024 px at 10 m (SAR =
  first PNG channel, the three are equal; optical grey = mean of RGB); the full image and
  two 600 x 600 crops (north-west and south-east corners). Mask: all pixels.

Columns: census, MI and structural (CFOG descriptor, ROEWA SAR / DoG optical gradient)
matchability against the truth (0, 0) as the protocol says, windows used, then the median
best census offset (dr, dc) of the windows (the pair's residual misregistration, by census)
and the three shares against that offset, rounded (a diagnostic only: the figures of the
issue are against (0, 0)). Wall time per row is the whole call (stretch, census, MI,
descriptors, search), numba compiled beforehand. Threads: NUMBA_NUM_THREADS.

Exits 0 with a message when the data folder is absent.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from saropt.io.raster import read_raster
from saropt.matchability import hit_share, summary, window_matchability

#: default location of the shared validation data, relative to the project root
DEFAULT_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
#: the s1s2_volkov pairs (file stems)
S1S2_PAIRS = ("048", "088", "176", "177", "271", "282")
#: side of the s1s2 crops [px]
CROP_PX = 600


def load_spacenet6(folder: Path, sar_bands: str = "band1"):
    """(sar dB, optical grey, mask) of the Rotterdam tile; ``sar_bands``: band1 or mean."""
    sar, _ = read_raster(folder / "sar_masked.tif", band=None)
    rgb, _ = read_raster(folder / "rgb_unmasked.tif", band=None)
    sar = sar.astype(np.float64)
    mask = np.all(np.isfinite(sar), axis=0)
    img = sar[0] if sar_bands == "band1" else np.where(mask, sar.mean(axis=0), np.nan)
    return img, rgb.astype(np.float64).mean(axis=0), mask


def load_s1s2(folder: Path, name: str):
    """(sar VH, optical grey, mask) of one s1s2_volkov pair."""
    sar, _ = read_raster(folder / "sar" / f"{name}.png", band=1)
    rgb, _ = read_raster(folder / "opt" / f"{name}.png", band=None)
    opt = rgb[:3].astype(np.float64).mean(axis=0)
    return sar.astype(np.float64), opt, np.ones(sar.shape, bool)


def cases(data: Path):
    """(label, sar, optical, mask) of every measured pair and crop."""
    root = data / "sar_optical"
    for bands in ("band1", "mean"):
        yield (f"spacenet6_rotterdam SAR {bands} (200x200)",) + load_spacenet6(
            root / "spacenet6_rotterdam", bands)
    n = CROP_PX
    for name in S1S2_PAIRS:
        sar, opt, mask = load_s1s2(root / "s1s2_volkov", name)
        h, w = sar.shape
        yield f"s1s2 {name} full ({h}x{w})", sar, opt, mask
        yield f"s1s2 {name} NW {n}x{n}", sar[:n, :n], opt[:n, :n], mask[:n, :n]
        yield (f"s1s2 {name} SE {n}x{n}", sar[h - n:, w - n:], opt[h - n:, w - n:],
               mask[h - n:, w - n:])


def measure(data: Path) -> list[dict]:
    """Matchability of every case, as rows of the table."""
    rows = []
    for label, sar, opt, mask in cases(data):
        t0 = time.perf_counter()
        res = window_matchability(sar, opt, mask, structural=True)
        wall = time.perf_counter() - t0
        med = np.median(res.census_offset, axis=0)
        at = tuple(int(v) for v in np.rint(med))
        tol = res.params.hit_tolerance_px
        rows.append({"case": label, **summary(res), "wall_s": wall,
                     "median_census_offset": [float(v) for v in med],
                     "census_at_median": hit_share(res.census_offset, at, tol),
                     "mi_at_median": hit_share(res.mi_offset, at, tol),
                     "structural_at_median": hit_share(res.structural_offset, at, tol)})
    return rows


def print_table(rows: list[dict]) -> None:
    print(f"{'case':40s} {'census':>7s} {'MI':>7s} {'struct':>7s} {'windows':>7s} "
          f"{'wall s':>7s} {'med off':>11s} {'census@':>7s} {'MI@':>7s} {'struct@':>7s}")
    for r in rows:
        dr, dc = r["median_census_offset"]
        print(f"{r['case']:40s} {r['census_matchability']:7.3f} {r['mi_matchability']:7.3f} "
              f"{r['structural_matchability']:7.3f} {r['windows']:7d} {r['wall_s']:7.2f} "
              f"{f'({dr:+.1f},{dc:+.1f})':>11s} {r['census_at_median']:7.3f} "
              f"{r['mi_at_median']:7.3f} {r['structural_at_median']:7.3f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shared data folder")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    if not (args.data / "sar_optical").is_dir():
        print(f"skipped: real SAR-optical pairs not found under {args.data / 'sar_optical'}")
        return 0
    # compile the numba kernels outside the timings
    rng = np.random.default_rng(0)
    window_matchability(rng.random((64, 64)), rng.random((64, 64)), structural=True)
    rows = measure(args.data)
    print_table(rows)
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
