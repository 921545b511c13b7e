# Products a GIS or photogrammetry user opens as they are (issue 17): the filled DSM of
# every cost, orthoimages of both images on one UTM grid, the cloud as PLY (optional).
# The images with their RPCs (sar_rpc/sar.vrt, adjustment/optical.vrt) come from the rules
# that make the RPCs.


def gis_products(area):
    """The files of this stage for one area (rule all wants them)."""
    out = [f"results/{area}/reconstruction/{cost}/dsm_filled.tif" for cost in COSTS]
    out += [f"results/{area}/ortho/{name}" for name in ("sar.tif", "optical.tif", "offsets.json")]
    out += [f"results/{area}/sar_rpc/sar.vrt", f"results/{area}/adjustment/optical.vrt"]
    if config["reconstruction"]["ply"]:
        out += [f"results/{area}/reconstruction/{cost}/points.ply" for cost in COSTS]
    return out


def ortho_truth_inputs(wildcards):
    """Synthetic areas: what the orthoimages are measured against (truth DSM, bias, model)."""
    if is_synthetic(wildcards.area):
        return {
            "truth_dsm": f"results/{wildcards.area}/scene/truth_dsm.tif",
            "truth": f"results/{wildcards.area}/scene/truth.json",
            "sar_annotation": f"results/{wildcards.area}/preprocess/sar.xml",
        }
    return {}


rule fill_dsm:
    input:
        dsm="results/{area}/reconstruction/{cost}/dsm.tif",
        points="results/{area}/reconstruction/{cost}/points.laz",
        srtm=raw_product("srtm"),
    output:
        dsm_filled="results/{area}/reconstruction/{cost}/dsm_filled.tif",
    params:
        code=library_code("fill_dsm.py"),
        max_distance_m=config["reconstruction"]["fill_max_distance_m"],
    log:
        "logs/{area}/reconstruction/{cost}/fill_dsm.log",
    benchmark:
        "benchmarks/{area}/reconstruction/{cost}/fill_dsm.tsv"
    threads: 1
    priority: PRIORITY_LONG_LEAVES + 1
    resources:
        # the DSM grid a few times over (float64 bands, two FFT convolutions) and one chunk
        # of points: well under 1 GB for the default areas
        mem_mb=1500,
    script:
        "../scripts/fill_dsm.py"


rule orthorectify:
    input:
        unpack(ortho_truth_inputs),
        # one cost's surface: the first of matching.costs
        dsm_filled=f"results/{{area}}/reconstruction/{COSTS[0]}/dsm_filled.tif",
        sar="results/{area}/preprocess/sar.tif",
        optical="results/{area}/preprocess/optical.tif",
        sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
        optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
    output:
        sar="results/{area}/ortho/sar.tif",
        optical="results/{area}/ortho/optical.tif",
        offsets="results/{area}/ortho/offsets.json",
    params:
        code=library_code("orthorectify.py"),
        spacing_m=config["preprocess"]["pixel_spacing_m"],
    log:
        "logs/{area}/ortho/orthorectify.log",
    benchmark:
        "benchmarks/{area}/ortho/orthorectify.tsv"
    threads: 1
    priority: PRIORITY_LONG_LEAVES
    resources:
        # both images and the grid's coordinates as float64 arrays
        mem_mb=2000,
    script:
        "../scripts/orthorectify.py"


rule point_cloud_ply:
    input:
        points="results/{area}/reconstruction/{cost}/points.laz",
    output:
        ply="results/{area}/reconstruction/{cost}/points.ply",
    params:
        code=library_code("point_cloud_ply.py"),
    log:
        "logs/{area}/reconstruction/{cost}/point_cloud_ply.log",
    threads: 1
    resources:
        mem_mb=1500,
    script:
        "../scripts/point_cloud_ply.py"
