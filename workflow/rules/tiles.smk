# Tiled matching and reconstruction (docs/design.md "Tiles and clusters", saropt.tiling): with
# config tiling.enabled the study area is cut into tiles in SAR geometry (checkpoint
# tile_layout), match_tile / reconstruct_tile run once per tile and cost as independent
# jobs, and the rules `match` and `reconstruct` merge them into the contract paths
# results/{area}/matching/{cost}/... and results/{area}/reconstruction/{cost}/..., so every
# downstream rule is unchanged. match_tile calls the untiled rule's own entry point
# (saropt.matching.files.match_files) on cut-out inputs; reconstruct_tile calls the library
# function reconstruct.py calls.
# With tiling off, matching.smk and reconstruction.smk define the one-job-per-area rules.

TILED = bool(config["tiling"]["enabled"])

# Peak resident memory of one match_tile job [MB], measured with /usr/bin/time -v (max
# RSS) on the munich area (docs/results.md): 500 MB for a 656 x 656 px outer window, 690-734
# for 1000 x 896, 960 for the untiled 1000 x 1500 image, each at 83 height hypotheses, the
# same for census and mi_census: about 300 MB + 5.2 MB per Mpx and hypothesis. Declared
# with a 25 % margin; a retry asks for 50 % more.
MATCH_TILE_BASE_MB = 400
MATCH_TILE_MB_PER_MPX_HYP = 6.5
# reconstruct_tile: localization and quality of every valid pixel of the outer window.
RECONSTRUCT_TILE_BASE_MB = 400
RECONSTRUCT_TILE_MB_PER_MPX = 400.0


def _tile_record(wildcards):
    """(layout record, tile record) of {area}, {tile}; the checkpoint has run by then."""
    with open(f"results/{wildcards.area}/tiles/layout.json") as f:
        record = json.load(f)
    tile = next(t for t in record["tiles"] if t["name"] == wildcards.tile)
    return record, tile


def _outer_mpx(tile):
    r0, r1, c0, c1 = tile["outer"]
    return (r1 - r0) * (c1 - c0) / 1e6


def match_tile_mem_mb(wildcards, attempt):
    """Declared memory of a match_tile job [MB] from its window and hypotheses."""
    record, tile = _tile_record(wildcards)
    mb = MATCH_TILE_BASE_MB + MATCH_TILE_MB_PER_MPX_HYP * _outer_mpx(tile) * record["n_hypotheses"]
    return int(mb * (1 + 0.5 * (attempt - 1)))


def reconstruct_tile_mem_mb(wildcards, attempt):
    _, tile = _tile_record(wildcards)
    mb = RECONSTRUCT_TILE_BASE_MB + RECONSTRUCT_TILE_MB_PER_MPX * _outer_mpx(tile)
    return int(mb * (1 + 0.5 * (attempt - 1)))


def tile_names(wildcards):
    """Names of the tiles of {area}, from the tile_layout checkpoint."""
    layout = checkpoints.tile_layout.get(area=wildcards.area).output.layout
    with open(layout) as f:
        return [t["name"] for t in json.load(f)["tiles"]]


def per_tile(pattern):
    """Input function: ``pattern`` expanded over the tiles of {area} (and its {cost})."""

    def _files(wildcards):
        return expand(pattern, area=wildcards.area, cost=wildcards.cost, tile=tile_names(wildcards))

    return _files


wildcard_constraints:
    tile="r[0-9]{3}_c[0-9]{3}",


checkpoint tile_layout:
    input:
        sar="results/{area}/preprocess/sar.tif",
        sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
        optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
        srtm=raw_product("srtm"),
    output:
        layout="results/{area}/tiles/layout.json",
    params:
        code=library_code("tile_layout.py"),
        area=area_cfg,
        cfg=config["tiling"],
        matching=config["matching"],
    log:
        "logs/{area}/tiles/tile_layout.log",
    threads: 1
    priority: PRIORITY_UPSTREAM
    resources:
        mem_mb=500,
    script:
        "../scripts/tile_layout.py"


if TILED:

    rule match_tile:
        input:
            unpack(truth_inputs),
            layout="results/{area}/tiles/layout.json",
            sar="results/{area}/preprocess/sar.tif",
            optical="results/{area}/preprocess/optical.tif",
            sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
            optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
            srtm=raw_product("srtm"),
        output:
            height="results/{area}/tiles/matching/{cost}/{tile}/height.tif",
            disparity="results/{area}/tiles/matching/{cost}/{tile}/disparity.tif",
            valid="results/{area}/tiles/matching/{cost}/{tile}/valid.tif",
            confidence="results/{area}/tiles/matching/{cost}/{tile}/confidence.tif",
            summary="results/{area}/tiles/matching/{cost}/{tile}/summary_part.json",
        params:
            code=library_code("match_tile.py"),
            area=area_cfg,
            cfg=config["matching"],
            tiling=config["tiling"],
        log:
            "logs/{area}/matching/{cost}/tiles/{tile}.log",
        benchmark:
            "benchmarks/{area}/matching/{cost}/tiles/{tile}.tsv"
        threads: 1  # many tiles per area run side by side (CPU / wall 1.5 at 2 threads)
        priority: PRIORITY_MATCHING
        resources:
            mem_mb=match_tile_mem_mb,
        script:
            "../scripts/match_tile.py"

    rule match:
        """Merge of the tiles: the contract outputs of paper 2.4 / 3.5 matching."""
        input:
            unpack(truth_inputs),
            layout="results/{area}/tiles/layout.json",
            sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
            height=per_tile("results/{area}/tiles/matching/{cost}/{tile}/height.tif"),
            disparity=per_tile("results/{area}/tiles/matching/{cost}/{tile}/disparity.tif"),
            valid=per_tile("results/{area}/tiles/matching/{cost}/{tile}/valid.tif"),
            confidence=per_tile("results/{area}/tiles/matching/{cost}/{tile}/confidence.tif"),
            summaries=per_tile("results/{area}/tiles/matching/{cost}/{tile}/summary_part.json"),
        output:
            height="results/{area}/matching/{cost}/height.tif",
            disparity="results/{area}/matching/{cost}/disparity.tif",
            valid="results/{area}/matching/{cost}/valid.tif",
            confidence="results/{area}/matching/{cost}/confidence.tif",
            summary="results/{area}/matching/{cost}/summary_part.json",
        params:
            code=library_code("merge_match_tiles.py"),
            area=area_cfg,
            cfg=config["matching"],
        log:
            "logs/{area}/matching/{cost}/match.log",
        benchmark:
            "benchmarks/{area}/matching/{cost}/match.tsv"
        threads: 1
        priority: PRIORITY_MATCHING
        resources:
            # max RSS of merge_match_tiles.py in strips of 256 rows (errors against the truth to a
            # temporary file): 303 MB at 1.5 Mpx, 321 MB at 6 Mpx (it grows with the image
            # width only): 321 MB + 25 %
            mem_mb=lambda wc, attempt: int(400 * (1 + 0.5 * (attempt - 1))),
        script:
            "../scripts/merge_match_tiles.py"

    rule reconstruct_tile:
        input:
            layout="results/{area}/tiles/layout.json",
            height="results/{area}/matching/{cost}/height.tif",
            valid="results/{area}/matching/{cost}/valid.tif",
            confidence="results/{area}/matching/{cost}/confidence.tif",
            sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
            optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
        output:
            points="results/{area}/tiles/reconstruction/{cost}/{tile}/points.npz",
        params:
            code=library_code("reconstruct_tile.py"),
            area=area_cfg,
            cfg=RECONSTRUCT_CFG,
        log:
            "logs/{area}/reconstruction/{cost}/tiles/{tile}.log",
        benchmark:
            "benchmarks/{area}/reconstruction/{cost}/tiles/{tile}.tsv"
        threads: 1
        priority: PRIORITY_RECONSTRUCTION
        resources:
            mem_mb=reconstruct_tile_mem_mb,
        script:
            "../scripts/reconstruct_tile.py"

    rule reconstruct:
        """Merge of the tiles: the contract outputs of paper 3.5 reconstruction (Fig 17)."""
        input:
            layout="results/{area}/tiles/layout.json",
            height="results/{area}/matching/{cost}/height.tif",
            valid="results/{area}/matching/{cost}/valid.tif",
            confidence="results/{area}/matching/{cost}/confidence.tif",
            sar_rpc="results/{area}/sar_rpc/sar.rpc.json",
            optical_rpc="results/{area}/adjustment/optical_adjusted.rpc.json",
            points=per_tile("results/{area}/tiles/reconstruction/{cost}/{tile}/points.npz"),
            # the points' LAS intensity: the SAR amplitude of their source pixels
            sar="results/{area}/preprocess/sar.tif",
        output:
            points="results/{area}/reconstruction/{cost}/points.laz",
            dsm="results/{area}/reconstruction/{cost}/dsm.tif",
            summary="results/{area}/reconstruction/{cost}/summary_part.json",
        params:
            code=library_code("merge_reconstruct_tiles.py"),
            area=area_cfg,
            cfg=RECONSTRUCT_CFG,
        log:
            "logs/{area}/reconstruction/{cost}/reconstruct.log",
        benchmark:
            "benchmarks/{area}/reconstruction/{cost}/reconstruct.tsv"
        threads: 1
        priority: PRIORITY_RECONSTRUCTION
        resources:
            # max RSS of merge_reconstruct_tiles.py, streamed (tiles to a temporary folder, then
            # bands of SAR rows; DSM binned by blocks): 247-253 MB at 1.5 Mpx, 251-256 MB at
            # 6 Mpx: flat, 256 MB + 25 %
            mem_mb=lambda wc, attempt: int(320 * (1 + 0.5 * (attempt - 1))),
        script:
            "../scripts/merge_reconstruct_tiles.py"
