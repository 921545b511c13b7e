"""Rule filter_srtm (paper 3.5): drop points more than srtm_threshold_m from SRTM.

Both heights are ellipsoidal: read_dem converts SRTM's EGM96 heights (see saropt.io.dem).
"""

import logging

from saropt.evaluate import srtm_filter_mask
from saropt.geodesy import transform_xy
from saropt.io.dem import read_dem, sample_dem
from saropt.io.las import extra_dimensions, read_points, write_points

log = logging.getLogger("filter_srtm")


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    cfg = snakemake.params.cfg
    xyz, crs, extra = read_points(snakemake.input.points)
    dem = read_dem(snakemake.input.srtm)
    lon, lat = transform_xy(xyz[:, 0], xyz[:, 1], crs, 4326)
    keep = srtm_filter_mask(xyz[:, 2], sample_dem(dem, lon, lat), cfg["srtm_threshold_m"])
    write_points(snakemake.output.filtered, xyz[keep], crs=crs,
                 extra={k: v[keep] for k, v in extra_dimensions(extra).items()})
    log.info("kept %d of %d points within %.1f m of SRTM", keep.sum(), len(xyz),
             cfg["srtm_threshold_m"])


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
