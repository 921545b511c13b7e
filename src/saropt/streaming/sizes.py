"""Every chunk, strip, block and cache size of the streaming work, in one place.

Each is a memory / speed trade-off, never a result: every streamed path gives the same
output bytes whatever these are (the tests vary them). Units in brackets; each comment
says what the size bounds and, where it was measured, the measurement.
"""

from __future__ import annotations

# ---------------------------------------------------------------------- chunked statistics
#: values read and reduced at once by saropt.streaming.stats [-] (8 MB of float64)
CHUNK_VALUES = 1 << 20

# --------------------------------- image blocks, strips and pixel chunks [px, rows, cells]
#: contiguous ranges per thread of a parallel loop (rows, points, windows, hypotheses) run by
#: saropt.parallel.run_chunks: more than one balances uneven rows; results do not depend on
#: it [-] (saropt.parallel.CHUNKS_PER_THREAD)
PARALLEL_CHUNKS_PER_THREAD = 4
#: row chunks of the DSM the SAR renderer splits into, each summed into its own float32
#: accumulators and the chunks added in order: a fixed count, so that the image is the same
#: for any thread count (it used to be the thread count: a --cores 1 run rendered other
#: bits); two threads at most work in parallel, memory is 3 x this x the image's float32
#: [-] (saropt.scene.sar_render.ACCUMULATOR_CHUNKS)
SAR_RENDER_CHUNKS = 2
#: side of the blocks in which the structural cost's local nodata fill is computed (only
#: blocks holding an invalid pixel, each with the Gaussian's reach around it) [px]
#: (saropt.matching.structural.FILL_BLOCK_PX)
STRUCTURAL_FILL_BLOCK_PX = 64
#: least rows per parallel chunk of the structural cost's fused blur (each chunk recomputes
#: the channels of 2 x reach rows around it; results do not depend on it) [rows]
#: (saropt.matching.structural.CHUNK_ROWS)
STRUCTURAL_CHUNK_ROWS = 64
#: chunks per thread of that blur (load balance against the recomputed rows) [-]
#: (saropt.matching.structural.CHUNKS_PER_THREAD)
STRUCTURAL_CHUNKS_PER_THREAD = 4
#: rows read at a time when preprocess checks a sub-scene's content [rows]
#: (saropt.preprocess.content.CONTENT_STRIP_ROWS)
CONTENT_STRIP_ROWS = 256
#: pixels triangulated per call of saropt.triangulate.triangulate in the multi-view DSM [px]
#: (saropt.stereo.multiview.CHUNK_PIXELS)
MULTIVIEW_CHUNK_PIXELS = 200_000
#: core edge of a block [px] (a 1152 x 1152 px window with the halo: ~11 MB of float64)
#: (saropt.adjustment.tiepoints.corners.BLOCK_PX)
CORNER_BLOCK_PX = 1024
#: output pixels per strip (the optical window of a 2x downsampling is 4 times that). Measured
#: (tools/benchmarks/preprocess_memory.py, max RSS / CPU s, munich 1.5 Mpx | munich_4x 6 Mpx):
#: 256 k: 266 / 2.6 | 276 / 7.6; 512 k: 289 / 2.8 | 292 / 6.6; 1 M: 325 / 2.8 | 338 / 6.5
#: (whole images: 352 / 2.9 | 678 / 6.7). About 225 MB of it is imports (cv2, rasterio,
#: numba) and the compiled sensor models, whatever the strip [px]
#: (saropt.preprocess.strips.STRIP_BUDGET_PX)
PREPROCESS_STRIP_BUDGET_PX = 1 << 19
#: fewest rows of a strip: the halos (non-local means 9 rows on each side with the
#: default 5 / 15 px windows) stay under a quarter of the rows computed [px]
#: (saropt.preprocess.strips.STRIP_MIN_ROWS)
PREPROCESS_STRIP_MIN_ROWS = 64
#: SAR pixels per side of a block [px]: at 1 m pixels and a 0.5 m DSM posting a block reads
#: about (2 x 512 + 2 x reach) cells a side, a few tens of MB with its local-maximum map
#: (saropt.scene.truth_blocks.TRUTH_BLOCK_PX)
TRUTH_BLOCK_PX = 512
#: DSM rows per strip when its height range is read [cells] (saropt.scene.truth_files.RANGE_STRIP_ROWS)
TRUTH_RANGE_STRIP_ROWS = 1024
#: DSM rows per strip when the changed share of the two dates is counted [cells]
#: (saropt.scene.generate.CHANGE_STRIP_ROWS)
CHANGE_STRIP_ROWS = 1024
#: DSM rows per strip when the reflectance map is formed [cells]
#: (saropt.scene.optical_render.STRIP_ROWS)
REFLECTANCE_STRIP_ROWS = 512
#: image rows per strip of :func:`saropt.scene.optical_render.camera_noise` [px]
#: (saropt.scene.optical_render.NOISE_STRIP_ROWS)
NOISE_STRIP_ROWS = 256
#: DSM rows per strip when the per-cell scattering maps are formed [cells]
#: (saropt.scene.sar_scatter.STRIP_ROWS)
SCATTER_STRIP_ROWS = 512
#: rows merged at a time [px] (the GeoTIFF tile height, so each strip fills whole tile rows)
#: (saropt.tiling.merge_match.STRIP_ROWS)
MERGE_STRIP_ROWS = 256
#: rows per strip when the valid pixels of the merged height map are counted: a multiple
#: of the GeoTIFF's 256-row blocks, so each block is read once [px]
#: (saropt.tiling.merge_reconstruct.COUNT_STRIP_ROWS)
COUNT_STRIP_ROWS = 256
#: pixels localized and compared with the truth per step, as a square block (its RPC Newton
#: temporaries are some tens of float64 arrays of this length)
#: (saropt.matching.height_summary.SUMMARY_CHUNK_PX)
SUMMARY_CHUNK_PX = 200_000
#: pixels per chunk of the quality computation (bounds memory) [-]
#: (saropt.reconstruction.points.QUALITY_CHUNK_PIXELS)
QUALITY_CHUNK_PIXELS = 1_000_000

# ------------------------------------------------------------- point chunks [points, rows]
#: points per chunk of :func:`saropt.io.las.read_point_chunks`: laspy's record (~30 B) plus x, y, z as
#: float64 (24 B) and a reprojected copy: about 100 MB per chunk (saropt.io.las.DEFAULT_CHUNK_POINTS)
LAS_CHUNK_POINTS = 1_000_000
#: LiDAR points per chunk of :func:`saropt.scene.reference.lidar_chunks`: easting, northing, grid coordinates,
#: noise and the (n, 3) block, float64 each, about 70 MB (saropt.scene.reference.LIDAR_CHUNK_POINTS)
LIDAR_CHUNK_POINTS = 1_000_000
#: points per chunk of the merged cloud (each held as the band's records, their sorted
#: copy, the LAZ record and the DSM bins: some 0.2 kB in all). Measured max RSS of the
#: merge (/usr/bin/time -v) munich / munich_4x: 1 M 348 / 421 MB (heap kept from larger
#: chunks), 250 k 279 / 290 MB, 100 k 253 / 256 MB (saropt.tiling.cloud_merge.DEFAULT_CHUNK_POINTS)
MERGE_CHUNK_POINTS = 100_000
#: points per chunk read from the reconstructed and filtered clouds: bounds the LAS record,
#: the SRTM sampler's temporaries (~20 float64 arrays of the chunk) and one chunk of results
#: (12 float64 per point) [-] (saropt.evaluation.files.EVAL_CHUNK_POINTS)
EVAL_CHUNK_POINTS = 250_000
#: points per chunk (the LAS record, its coordinates, lon / lat and the DEM samples:
#: some 0.2 kB per point) (saropt.evaluation.filter_files.CHUNK_POINTS)
FILTER_CHUNK_POINTS = 250_000
#: points per vectorised chunk: (chunk, k, 3) float64 temporaries stay ~100 MB
#: (saropt.evaluation.knn.CHUNK_POINTS)
KNN_CHUNK_POINTS = 250_000
#: rows per write when streaming a column into an .npz member [-] (8 MB of float64)
#: (saropt.io.point_bins.NPZ_WRITE_ROWS)
NPZ_WRITE_ROWS = 1 << 20

# ----------------------------------------------------------------------- ground blocks [m]
#: side of the square ground blocks [m]: ~600 k LiDAR points per halo at 6.25 pts/m^2.
#: Measured on Munich (10 M LiDAR points, one core): peak RSS of the evaluate script
#: 0.45 GB at 125 m, 0.49 GB at 250 m, 0.68 GB at 500 m, 0.94 GB at 1000 m; times equal
#: within the noise of a shared machine (24-28 s at 125-250 m)
#: (saropt.evaluation.blocks.DEFAULT_BLOCK_SIZE_M)
EVAL_BLOCK_SIZE_M = 250.0

# --------------------------------------------- GDAL block caches while a file is open [MB]
#: GDAL block cache while a reader is open [MB]: the 256 x 256 px tiles of a 1152 x 1152 px
#: float32 corner block (25 tiles, 6.4 MB) with room to spare; a candidate's window
#: touches a few tiles (saropt.io.raster_windows.WINDOW_CACHE_MB)
WINDOW_CACHE_MB = 8
#: GDAL block cache while a DEM is read by windows [MB] (its default, 5 % of the RAM, would
#: end up holding the whole file) (saropt.io.dem_windows.WINDOW_CACHE_MB)
DEM_WINDOW_CACHE_MB = 32
#: GDAL block cache while strips are read or written [MB]: one tile row of a 16 k px wide
#: float32 image (256 x 16384 x 4 B = 16 MB) in and one out (saropt.io.raster_strips.STRIP_CACHE_MB)
STRIP_CACHE_MB = 32
#: GDAL block cache while the DSM is written [MB]: GDAL's default (5 % of the RAM) would
#: keep every written block until the file is closed (saropt.io.dsm_bins.WRITE_CACHE_MB)
DSM_WRITE_CACHE_MB = 16
