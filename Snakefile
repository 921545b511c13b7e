# saropt: SAR-optical stereogrammetry over urban areas (Bagheri et al., ISPRS J. 2018).
#
#   snakemake --cores 2                 every study area in config: summary.json, figures, tables.md
#   snakemake --cores 2 validation      real-data cases (Sentinel-1 / ICEYE orbits, Pleiades pair)
#   snakemake --cores 2 --report report.html
#
# The config is validated against workflow/schemas/config.schema.yaml at start-up (an
# unknown key or a value out of range stops the run naming it), and every area file against
# workflow/schemas/area.schema.yaml.

from snakemake.utils import min_version

from saropt.workflow_locks import keep_other_runs_locks

min_version("8.0")
# a second invocation in this folder must not remove a running one's lock (Snakemake 9.17+)
keep_other_runs_locks()


# Read once by saropt first, so that a YAML syntax error names the file, line and column
# (Snakemake's own message names neither; it reads --configfile files before this file runs).
from pathlib import Path

from saropt.config import load_yaml

if Path("config/config.yaml").is_file():
    load_yaml("config/config.yaml")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/scene.smk"
include: "workflow/rules/sar_rpc.smk"
include: "workflow/rules/adjustment.smk"
include: "workflow/rules/epipolar.smk"
include: "workflow/rules/tiles.smk"
include: "workflow/rules/matching.smk"
include: "workflow/rules/reconstruction.smk"
include: "workflow/rules/evaluation.smk"
include: "workflow/rules/products.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/validation.smk"


rule all:
    input:
        expand("results/{area}/summary.json", area=AREAS),
        "results/tables.md",
        [f for area in AREAS for f in gis_products(area)],
    default_target: True
