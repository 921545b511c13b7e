# Paper 3.1 (Table 1, Figs 7-8): synthetic study areas, and the paper-like preprocessing
# that applies to real products too.


rule generate_scene:
    """Procedural city seen by a TerraSAR-X-like SAR and a WorldView-2-like pushbroom camera."""
    output:
        sar="results/{area}/scene/sar.tif",
        sar_annotation="results/{area}/scene/sar.xml",
        optical="results/{area}/scene/optical.tif",
        lidar="results/{area}/scene/lidar.laz",
        srtm="results/{area}/scene/srtm.tif",
        tie_points="results/{area}/scene/tie_points.csv",
        check_points="results/{area}/scene/check_points.csv",
        truth_dsm="results/{area}/scene/truth_dsm.tif",
        truth="results/{area}/scene/truth.json",
        figure=report(
            "results/{area}/figures/fig07_scene_images.png",
            category="3.1 Study areas",
            caption="../report/scene.rst",
        ),
    params:
        code=library_code("generate_scene.py"),
        area=area_cfg,
        cfg=config["scene"],
        preprocess=config["preprocess"],
    log:
        "logs/{area}/scene/generate_scene.log",
    benchmark:
        "benchmarks/{area}/scene/generate_scene.tsv"
    threads: AREA_THREADS
    resources:
        # max RSS (tools/benchmarks/scale_4x.py): 844 MB for a 1000 x 1500 px study area, 1919 MB
        # for 2000 x 3000 px: the city grid is held whole (about 240 MB per Mpx of the SAR
        # study area), 490 MB + 240 MB per Mpx, +50 % (Berlin's grid is denser per pixel)
        mem_mb=lambda wc, attempt: int((490 + 240e-6 * AREA_CFG[wc.area]["study"]["rows"] *
                                        AREA_CFG[wc.area]["study"]["cols"]) * 1.5
                                       * (1 + 0.5 * (attempt - 1))),
    script:
        "../scripts/generate_scene.py"


rule preprocess:
    """Resample both images to 1 m x 1 m, filter SAR speckle, crop the study sub-scenes (paper 3.1)."""
    input:
        sar=raw_product("sar"),
        sar_annotation=raw_product("sar_annotation"),
        optical=raw_product("optical"),
        # optional for a real area: absent, the preprocessed file holds no point
        tie_points=raw_product("tie_points", optional=True),
        check_points=raw_product("check_points", optional=True),
    output:
        sar="results/{area}/preprocess/sar.tif",
        sar_annotation="results/{area}/preprocess/sar.xml",
        optical="results/{area}/preprocess/optical.tif",
        tie_points="results/{area}/preprocess/tie_points.csv",
        check_points="results/{area}/preprocess/check_points.csv",
        summary="results/{area}/preprocess/summary_part.json",
    params:
        code=library_code("preprocess.py"),
        area=area_cfg,
        cfg=config["preprocess"],
    log:
        "logs/{area}/preprocess/preprocess.log",
    benchmark:
        "benchmarks/{area}/preprocess/preprocess.tsv"
    threads: AREA_THREADS
    priority: PRIORITY_UPSTREAM
    resources:
        # max RSS of the preprocessing by row strips: 276-282 MB at 1.5 Mpx, 286-292 MB at
        # 6 Mpx: flat, 292 MB + 25 %
        mem_mb=370,
    script:
        "../scripts/preprocess.py"


rule prepare_dem:
    """A real area's DEM (products.srtm or products.dem) as ellipsoidal heights, from the
    vertical datum it is declared in (products.dem_vertical_datum, the file's, else EGM96)."""
    input:
        dem=lambda wildcards: AREA_CFG[wildcards.area]["products"]["srtm"],
    output:
        dem="results/{area}/preprocess/dem_ellipsoidal.tif",
    params:
        code=library_code("prepare_dem.py"),
        vertical_datum=lambda wildcards: AREA_CFG[wildcards.area]["products"]["dem_vertical_datum"],
    log:
        "logs/{area}/preprocess/prepare_dem.log",
    threads: 1
    priority: PRIORITY_UPSTREAM
    resources:
        # the DEM as float64 twice (heights and the undulation): a city's 1" DEM is a few MB
        mem_mb=1000,
    script:
        "../scripts/prepare_dem.py"


rule scene_truth:
    """The optical image resampled into the preprocessed SAR geometry through the truth DSM."""
    input:
        sar="results/{area}/preprocess/sar.tif",
        sar_annotation="results/{area}/preprocess/sar.xml",
        optical="results/{area}/preprocess/optical.tif",
        truth_dsm="results/{area}/scene/truth_dsm.tif",
        truth="results/{area}/scene/truth.json",
    output:
        coregistered="results/{area}/scene/truth_optical_in_sar.tif",
        summary="results/{area}/scene/summary_part.json",
        figure=report(
            "results/{area}/figures/fig08_pair_in_sar_geometry.png",
            category="3.1 Study areas",
            caption="../report/scene.rst",
        ),
    params:
        code=library_code("scene_truth.py"),
        area=area_cfg,
        cfg=config["scene"],
    log:
        "logs/{area}/scene/scene_truth.log",
    benchmark:
        "benchmarks/{area}/scene/scene_truth.tsv"
    threads: AREA_THREADS
    priority: PRIORITY_LONG_LEAVES
    resources:
        mem_mb=2000,
    script:
        "../scripts/scene_truth.py"
