"""Rule fit_sar_rpc (paper 2.1, 3.2, Table 2): terrain-independent RPCs of the SAR image.

Reads the (preprocessed) TerraSAR-X L1B annotation, fits a cubic RPC00B to its range-Doppler
model over a VGCP cube spanning the area's mean height + [height_min_m, height_max_m], and
writes the RPC as JSON (GDAL keys) and as .RPB (where GDAL reads it), Table 2 as CSV and the
``sar_rpc`` summary part.
"""

import csv
import io
import logging

from saropt.io.atomic import write_json, write_text
from saropt.io.rpc_writers import write_rpb, write_rpc_json
from saropt.io.terrasarx import read_tsx_annotation
from saropt.rpcfit import fit_rpc

log = logging.getLogger("fit_sar_rpc")


def table2_csv(report) -> str:
    """Table 2 (one row per point set: vgcp, check) as CSV text."""
    rows = report.table_rows()
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6e}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def mean_height(area: dict, meta: dict) -> float:
    """The area's mean height [m, ellipsoidal]: the area file's, else the annotation's."""
    for key in ("mean_height_m", "mean_height"):
        if area and area.get(key) is not None:
            return float(area[key])
    return float(meta["scene_average_height_m"])


def run(annotation, outputs: dict, cfg: dict, area: dict | None = None) -> dict:
    model, meta = read_tsx_annotation(annotation)
    h0 = mean_height(area or {}, meta)
    height_range = (h0 + float(cfg["height_min_m"]), h0 + float(cfg["height_max_m"]))
    log.info("fitting %s over heights %.1f .. %.1f m (mean %.1f m)", model, *height_range, h0)
    rpc, report = fit_rpc(model, height_range=height_range, grid_size=int(cfg["grid_size"]),
                          layers=int(cfg["layers"]), regularization=cfg["regularization"])
    write_rpc_json(outputs["rpc_json"], rpc)
    write_rpb(outputs["rpb"], rpc)
    write_text(outputs["table2"], table2_csv(report))
    summary = dict(report.summary(), height_min_m=height_range[0],
                   height_max_m=height_range[1])
    write_json(outputs["summary"], {"sar_rpc": summary})
    log.info("Table 2: %s", summary)
    return summary


def main(snakemake):
    logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, force=True)
    out = snakemake.output
    run(snakemake.input.annotation,
        {"rpc_json": out.rpc_json, "rpb": out.rpb, "table2": out.table2,
         "summary": out.summary},
        snakemake.params.cfg, dict(snakemake.params.area))


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
