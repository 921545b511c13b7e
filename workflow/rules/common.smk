# Helpers shared by all rules: config validation, study areas, product paths.
import json
from pathlib import Path

from saropt.area_products import check_tie_point_sources, has_product, inputs_summary
from saropt.code_digest import library_digest
from saropt.config import load_area, validate_config, write_resolved_config
from saropt.scene.recipe import check_area

# Validate the merged config (config.yaml + --config overrides) and fill defaults.
SCHEMA_DIR = Path(workflow.basedir) / "workflow" / "schemas"
# Nested --config values arrive as strings: they are coerced against the schema, and an
# error is blamed on the command line or the --configfile that set the key.
config = validate_config(
    config,
    schema_path=SCHEMA_DIR / "config.schema.yaml",
    overrides=workflow.config_settings.config,
    override_files=workflow.config_settings.configfiles,
)

AREAS = list(config["areas"])
AREA_CFG = {
    name: load_area(
        Path(config["area_dir"]) / f"{name}.yaml",
        schema_path=SCHEMA_DIR / "area.schema.yaml",
    )
    for name in AREAS
}
# Impossible geometry (sensors not seeing the same scene, inverted ranges) stops at start-up.
for _name, _area in AREA_CFG.items():
    check_area(_area, source=Path(config["area_dir"]) / f"{_name}.yaml")
    # an area without manual tie points needs the automatic ones
    check_tie_point_sources(_area, config["adjustment"],
                            source=Path(config["area_dir"]) / f"{_name}.yaml")
COSTS = list(config["matching"]["costs"])


def _run_cores():
    """The run's --cores (2 where Snakemake gives none: a cluster executor, --report)."""
    try:
        cores = workflow.cores  # raises when no --cores was given
    except Exception:
        cores = None
    return cores if isinstance(cores, int) and cores > 0 else 2


# Threads of the jobs that each area runs once, one after the other (scene, preprocess,
# truth): the run's cores shared by the areas, whose chains run side by side, at most 2
# (these rules keep 1.2-1.4 cores busy at 2 threads: tools/benchmarks/cold_start.py). On 2
# cores with both default areas every job has 1 thread and two always run at once; a 2-thread
# job beside 1-thread ones waited until both cores were free (issue 19: 62 % of the default
# run's time had one job running). The outputs do not depend on the thread count.
AREA_THREADS = max(1, min(2, _run_cores() // max(len(AREAS), 1)))
# Job priorities (higher first among the jobs ready at once), falling along each area's
# chain to its evaluation (preprocess, RPCs, tiles > matching > reconstruction > evaluation),
# so that a later stage of one area never holds back an earlier one of the other; the
# LiDAR's binning fills a free core before the evaluation needs it; of the products,
# figures and summaries beside the chain, the long ones go first (the scene truth, the
# evaluation's figures, the filled DSM and the orthoimages through it: 7-16 s a job) and
# the short ones (epipolar analysis, summaries: priority 0) fill the rest. Without them
# the default run ended on one area's evaluation alone, and the tiny one on its scene
# truth (issue 19).
PRIORITY_UPSTREAM = 50
PRIORITY_MATCHING = 40
PRIORITY_RECONSTRUCTION = 30
PRIORITY_EVALUATION = 20
PRIORITY_LIDAR_BLOCKS = 10
PRIORITY_LONG_LEAVES = 5
# The reconstruct rules' own parameters: the keys of the products built from their outputs
# (products.smk: the filled DSM, the PLY) are left out, so changing them reruns only those.
RECONSTRUCT_CFG = {k: v for k, v in config["reconstruction"].items()
                   if k not in ("fill_max_distance_m", "ply")}


wildcard_constraints:
    area="|".join(AREAS) if AREAS else "[A-Za-z0-9_]+",
    cost="mi|census|mi_census|structural|structural_census",


def repo_file(relative):
    """A file of the repository (``resources/...``) as rules should name it: relative to the
    working directory when that is the repository, so a moved or copied project plans
    nothing; absolute when the workflow runs elsewhere (``--directory``)."""
    path = Path(workflow.basedir) / relative
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def library_code(script):
    """The ``params: code=`` entry of the rules that run workflow/scripts/{script}, the
    digest of the saropt modules the script imports (:mod:`saropt.code_digest`), so a change
    to the library code reruns the rules that use it (Snakemake's ``params`` trigger), as a
    script change does."""
    return library_digest(Path(workflow.basedir) / "workflow" / "scripts" / script)


def area_cfg(wildcards):
    """The validated study-area dictionary of {area}."""
    return AREA_CFG[wildcards.area]


def is_synthetic(area):
    return AREA_CFG[area]["kind"] == "synthetic"


def area_has(area, key):
    """True when {area} has product ``key`` (synthetic areas generate every product; a real
    area may leave out lidar, tie_points and check_points: saropt.area_products)."""
    return has_product(AREA_CFG[area], key)


def raw_product(key, optional=False):
    """Input function: a raw product of {area}; generated for synthetic areas, the user's file otherwise.

    key is one of sar, sar_annotation, optical, lidar, srtm, tie_points, check_points. A real
    area's DEM is its ellipsoidal copy (rule prepare_dem). A product the area does not have
    is no input where ``optional`` (the rule copes without it), else an error naming it.
    """
    generated = {
        "sar": "results/{area}/scene/sar.tif",
        "sar_annotation": "results/{area}/scene/sar.xml",
        "optical": "results/{area}/scene/optical.tif",
        "lidar": "results/{area}/scene/lidar.laz",
        "srtm": "results/{area}/scene/srtm.tif",
        "tie_points": "results/{area}/scene/tie_points.csv",
        "check_points": "results/{area}/scene/check_points.csv",
    }

    def _path(wildcards):
        if is_synthetic(wildcards.area):
            return generated[key].format(area=wildcards.area)
        if key == "srtm":
            return f"results/{wildcards.area}/preprocess/dem_ellipsoidal.tif"
        if not area_has(wildcards.area, key):
            if optional:
                return []
            raise ValueError(f"area {wildcards.area} has no products.{key} (its area file "
                             f"leaves it out): this target needs it")
        return AREA_CFG[wildcards.area]["products"][key]

    return _path


def truth_inputs(wildcards):
    """Truth files of a synthetic area (empty for a real one): used only for reporting."""
    if is_synthetic(wildcards.area):
        return {
            "truth_dsm": f"results/{wildcards.area}/scene/truth_dsm.tif",
            "truth": f"results/{wildcards.area}/scene/truth.json",
        }
    return {}


def summary_parts(wildcards):
    """Every stage's summary fragment of {area}, merged into results/{area}/summary.json."""
    a = wildcards.area
    parts = [
        f"results/{a}/preprocess/summary_part.json",
        f"results/{a}/sar_rpc/summary_part.json",
        f"results/{a}/adjustment/summary_part.json",
        f"results/{a}/epipolar/summary_part.json",
    ]
    if is_synthetic(a):
        parts.append(f"results/{a}/scene/summary_part.json")
        parts.append(f"results/{a}/evaluation/error_budget/summary_part.json")
    for cost in COSTS:
        parts += [
            f"results/{a}/matching/{cost}/summary_part.json",
            f"results/{a}/reconstruction/{cost}/summary_part.json",
        ]
        # no LiDAR, no evaluation: summary.json says "not measured (no LiDAR)"
        if area_has(a, "lidar"):
            parts.append(f"results/{a}/evaluation/{cost}/summary_part.json")
    return parts


def summary_figures(wildcards):
    """The figure folders summarize_area waits for (no evaluation figures without a LiDAR)."""
    a = wildcards.area
    out = {"epipolar_figures": f"results/{a}/figures/epipolar"}
    if area_has(a, "lidar"):
        out["figures"] = f"results/{a}/figures/evaluation"
    return out


# The resolved config is written beside the results at start-up, for provenance.
onstart:
    write_resolved_config(config, "results/config.resolved.yaml")


def error_budget_inputs(wildcards):
    """The truth in SAR geometry and every cost's height, valid and confidence rasters."""
    a = wildcards.area
    out = {"truth": f"results/{a}/scene/truth_optical_in_sar.tif",
           "truth_dsm": f"results/{a}/scene/truth_dsm.tif",
           "sar_rpc": f"results/{a}/sar_rpc/sar.rpc.json"}
    for cost in COSTS:
        for key in ("height", "valid", "confidence"):
            out[f"{key}_{cost}"] = f"results/{a}/matching/{cost}/{key}.tif"
    return out
