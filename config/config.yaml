# saropt workflow configuration. Every key is validated against
# workflow/schemas/config.schema.yaml at start-up: an unknown key or a value out of range
# stops the run and names it. Override on the command line, e.g.
#   snakemake --cores 2 --config 'areas=[tiny]'

# Study areas to run: names of files config/areas/{name}.yaml. The defaults are the
# synthetic Munich and Berlin areas of the paper's Table 1; add your own area file
# (kind: real, with product paths) and list it here.
areas: [munich, berlin]

# Folder holding the study-area files.
area_dir: config/areas

# --- scene: synthetic study-area generation (only for areas of kind: synthetic) -------------
scene:
  # Number of worker threads for rendering (numba); 0 = the rule's threads.
  render_threads: 0

# --- preprocess: paper 3.1, applied to real and synthetic products alike ----------------------
preprocess:
  # Output pixel spacing of both images after resampling [m] (the paper: 1 m x 1 m).
  pixel_spacing_m: 1.0
  # SAR speckle filter: nlmeans (non-local means on log amplitude) or none.
  speckle_filter: nlmeans
  # Non-local means filtering strength on log-amplitude (larger = smoother) [-]. Measured
  # (docs/studies/speckle-filter-and-sgm-penalties.md): h 0.6 smooths away the structure census
  # matches on; 0.3 keeps it (Berlin crops: median height error 1.06-1.21 m at 0.6, 0.81-0.94 m at 0.3).
  nlmeans_h: 0.3
  # Non-local means patch size [px, odd].
  nlmeans_patch_px: 5
  # Non-local means search window size [px, odd].
  nlmeans_search_px: 15

# --- sar_rpc: paper 2.1, 3.2, Table 2 ----------------------------------------------------------
sar_rpc:
  # Virtual GCPs per image side (n x n grid) [-].
  grid_size: 20
  # Height layers of the virtual GCP cube [-].
  layers: 10
  # Lowest height the RPC must cover, relative to the area's mean height [m].
  height_min_m: -200.0
  # Highest height the RPC must cover, relative to the area's mean height [m]; the
  # epipolar analyses trace 0-1200 m above the mean, so keep this above 1200.
  height_max_m: 1300.0
  # Tikhonov weight choice: gcv (generalised cross-validation), lcurve, or a fixed number.
  regularization: gcv

# --- adjustment: paper 2.3, 3.4, Tables 3-4 ------------------------------------------------------
adjustment:
  # Bias model of the optical RPC in image space: shift (2 unknowns) or affine (6, Eq. 33).
  model: shift
  # Height at which SAR tie points are localized: mean (area mean height), srtm or lidar
  # (where the SAR ray meets that surface), or column (the tie-point CSV's height_m). A real
  # area without a LiDAR takes lidar as srtm (the DEM), with a logged note.
  height_source: lidar
  # Tie points whose residual exceeds this are dropped, iteratively [px].
  outlier_threshold_px: 3.0
  # Maximum iterations of the least-squares adjustment [-].
  max_iterations: 20
  # Convergence: stop when the parameter update is below this [px].
  tolerance_px: 1.0e-6
  # Automatic SAR-optical tie points (beyond the paper; the manual ones are always used).
  auto_tie_points: true
  # How (issue 27): registration resamples the optical image into the SAR geometry through
  # the LiDAR (or, without one, the DEM), keeps the pixels where that surface says both
  # sensors see one point (no layover, shadow or occlusion), and registers CFOG descriptors
  # over the whole image and a grid of templates; corners matches small templates at SAR
  # corners (auto_similarity and the keys below it).
  auto_method: registration
  # registration: half size of a template [px] (129 px templates: CFOG's published use).
  registration_template_px: 64
  # registration: distance of template centres [px].
  registration_spacing_px: 64
  # registration: half size of the whole-image search [SAR px] (covers the RPC's bias).
  registration_search_px: 24
  # registration: spatial smoothing of the CFOG channels [px].
  registration_sigma_px: 2.0
  # registration: a template needs this share of usable pixels [-].
  registration_min_valid: 0.2
  # registration: a correlation whose second peak reaches this share of its first is
  # ambiguous (the whole image's stops the estimate) [-].
  registration_max_ambiguity: 0.9
  # Number of SAR corner candidates to try for automatic tie points [-].
  auto_candidates: 200
  # Similarity of automatic tie points: census (Hamming distance of census codes, the
  # matcher's cost), mi (Mutual Information) or orientation (gradient-orientation
  # descriptor with NCC) or structural (the matcher's CFOG descriptor, mean correlation).
  # Only census recovered the bias on both study areas before issue 13
  # (docs/studies/automatic-tie-points.md).
  auto_similarity: census
  # Half size of the SAR template of an automatic tie point [px].
  auto_template_px: 20
  # Half size of the search around the RPC prediction [px] (it must cover the optical
  # RPC's bias; raise it for a worse RPC).
  auto_search_px: 12
  # Gaussian sigma on the SAR log amplitude before the tie-point similarity [px] (0 none).
  # census wants the speckle-filtered image as it is (0); mi needed 2 (Munich: 0 -> 6 of
  # 31 matches consistent, 1.5 -> 10 of 38, 2 -> 12 of 39, 3 -> 3 of 25).
  auto_sar_smoothing_px: 0.0
  # census with a LiDAR: compare only the template pixels whose ground point lies within
  # this of the height hypothesis' plane, and take the plane's median height [m] (0 off).
  auto_plane_tol_m: 2.0
  # Lowest similarity score of an automatic tie point's peak [-] (census: 1 - 2 x mean
  # Hamming distance / bits, 0 = unrelated; mi: bits).
  auto_min_score: 0.2
  # Rejection threshold of automatic tie points in the robust adjustment [px].
  auto_threshold_px: 1.0
  # When the automatic tie points are reliable, estimate the bias from manual and automatic
  # ones together, each group weighted by its own a-posteriori sigma0 (false: manual only).
  auto_combine: true
  # A real area without manual tie points (products.tie_points left out) is adjusted with
  # the automatic ones alone; when too few of them are reliable the run stops naming the
  # numbers found and needed. true keeps the vendor RPC unadjusted instead (Table 3 says
  # "not adjusted"), with a warning: for an optical RPC known to be good enough.
  vendor_rpc_fallback: false

# --- epipolar: paper 2.2, 3.3, Figs 9-14 ---------------------------------------------------------
epipolar:
  # Lowest traced height, relative to the area's mean height [m] (paper: 0).
  height_min_m: 0.0
  # Highest traced height, relative to the area's mean height [m] (paper: 1200).
  height_max_m: 1200.0
  # Height step of the traced curves [m] (paper: 10 m).
  height_step_m: 10.0

# --- matching: paper 2.4, 3.5 --------------------------------------------------------------------
matching:
  # Cost functions to run, one match job each: mi, census, mi_census (alpha*MI + (1-alpha)*Census),
  # structural (dense oriented-gradient descriptor, CFOG with a ROEWA SAR gradient:
  # saropt.matching.structural), structural_census (w*structural + (1-w)*Census).
  costs: [census, mi, mi_census]
  # Weight of MI in mi_census (Eq. 43) [-].
  alpha: 0.5
  # Weight w of the structural cost in structural_census [-].
  structural_weight: 0.5
  # Sigma of the spatial Gaussian of the structural (CFOG) descriptor
  # (saropt.matching.structural; its scales chosen on the tiny area: docs/structural.md) [px].
  structural_sigma_px: 1.0
  # ROEWA scale alpha of the structural descriptor's SAR gradient [px].
  structural_roewa_alpha_px: 2.0
  # Sigma of the derivative of Gaussian of the structural descriptor's optical gradient [px].
  structural_dog_sigma_px: 1.0
  # Height search range: mean (area mean height +- height_halfrange_m) or srtm (per pixel).
  height_source: srtm
  # Half-width of the height search range [m] (paper: 20 m).
  height_halfrange_m: 20.0
  # Census window (rows, cols) [px], odd, up to 7 x 9 (7 rows x 9 columns, 62 bits); the
  # order of the library (SGMParams, census_transform); an old [9, 7] (width, height) is
  # this window and is refused, naming the key.
  census_window: [7, 9]
  # SGM aggregation paths: 8 or 16 (paper: 16).
  paths: 16
  # Hierarchy levels of hierarchical matching (paper: 4).
  levels: 4
  # SGM penalty for a one-step jump, on the normalised cost scale [-] (re-chosen with the
  # cost filter on the parameter area: docs/studies/matching-error-budget.md).
  p1: 0.6
  # SGM penalty for larger jumps, on the normalised cost scale [-] (16 paths allow < 3).
  p2: 2.8
  # Adapt P2 to the reference intensity gradient.
  p2_adaptive: false
  # Left-right consistency check.
  lr_check: true
  # Left-right check threshold [hypothesis steps].
  lr_threshold: 1.0
  # Quadratic subpixel refinement of the winner.
  subpixel: true
  # Minimum connected region size [px]; 0 disables the filter (the paper switched it off).
  min_region_px: 0
  # Cost-volume filter: every hypothesis' cost is averaged over this square window before
  # SGM [px, odd; 0 = off]. A single pixel's SAR-optical cost hardly prefers the true height;
  # chosen on the parameter area (config/areas/param.yaml): 21 px halves the kept cloud's
  # median height error on open ground, but blurs roof edges (docs/studies/
  # matching-error-budget.md). Lower it for pairs with a reliable per-pixel cost.
  cost_filter_px: 21
  # Lowest combined confidence of a kept match (matching/{cost}/confidence.tif,
  # saropt.matching.confidence) [0..1]; valid.tif, the LAZ and the DSM keep only the pixels at
  # or above it, height.tif keeps every consistent height. 0 keeps every consistent match.
  # 0.75 kept about 22 % of the parameter area's SAR pixels.
  confidence_min: 0.75
  # Random seed of the coarsest-level MI initialisation [-].
  seed: 2018

# --- tiling: matching and reconstruction per tile (docs/design.md "Tiles and clusters"), merged seamlessly ------
tiling:
  # Run match and reconstruct as one job per tile (false: one job per area and cost).
  enabled: true
  # Largest tile core (rows and cols) in SAR geometry [px]; chosen by measurement
  # (docs/studies/tiling.md): peak memory per match job grows with its square. Lower it for small nodes.
  tile_size_px: 1024
  # Overlap on every side of a tile [px]; 0 = automatic: search-range hypotheses + census
  # half-window + sgm_context_px, rounded up to the hierarchy alignment 2**(levels-1).
  overlap_px: 0
  # SGM path context added to the automatic overlap [px] (saropt.tiling).
  sgm_context_px: 48
  # Give each tile job only the optical window its SAR tile can see over the search range
  # (memory independent of the scene); false passes the whole optical image.
  crop_optical: true

# --- reconstruction: paper 3.5, Fig 17 ------------------------------------------------------------
reconstruction:
  # DSM grid spacing [m].
  dsm_resolution_m: 1.0
  # Two-ray intersection check: report pixels whose SAR-localized point and the two-ray
  # intersection differ by more than this [m].
  intersection_tolerance_m: 1.0
  # Filled DSM (dsm_filled.tif): an empty cell takes the inverse-distance mean of the
  # measured cells within this distance, SRTM beyond it [m]. Raise it for sparse clouds.
  fill_max_distance_m: 10.0
  # Also write each cloud as binary PLY (points.ply) for tools without LAS/LAZ support
  # (Debian's CloudCompare); off by default: it doubles the cloud's disk use.
  ply: false

# --- evaluation: paper 3.5, Tables 5-6, Figs 18-22 ----------------------------------------------
evaluation:
  # Nearest LiDAR points for the local plane (paper: 6) [-].
  knn: 6
  # SRTM-based filter: drop points more than this from SRTM [m] (paper: 5 m).
  srtm_threshold_m: 5.0
  # Points within this distance of the reference count as "good" in Figs 20-21 [m].
  near_threshold_m: 1.0
  # Evaluation runs through square ground blocks of this side, one at a time, so its memory
  # does not grow with the LiDAR's area; results do not depend on it; peak memory grows with
  # it (docs/studies/memory.md) [m].
  block_size_m: 250.0

# --- validation: real-data target `snakemake validation` -----------------------------------------
validation:
  # Folder of s2p's test data (real Pleiades pair and triplet with s2p's DSMs); a case that
  # is absent is reported plainly ("status": "data_absent"), never an error.
  s2p_pair_dir: ../shared/data/stereo/s2p
  # s2p cases expected there (input_<case>/ with expected_output/<case>/dsm.tif); any other
  # case the folder holds runs too. A case with 3 images also gets the three-view DSM.
  s2p_cases: [pair, triplet]
  # Dense matching of every pair of those cases: only the keys of `matching` that differ (optical-optical at
  # 0.5 m with 1.9 m per height step wants stiffer penalties than SAR-optical; measured on the
  # pair, see docs/results.md, "Real-data validation").
  s2p_pair_matching:
    # epipolar (curves in the reference geometry, as the paper) or rectified (local affine
    # rectification with match_rectified, a cross-check).
    method: epipolar
    # Shift the second image across its epipolar curves by the median offset of SIFT matches
    # (its relative pointing error, 0.74 px here) before matching.
    correct_pointing: true
    # Cost function (census was best here; mi and mi_census also meet the target).
    cost: census
    # SGM paths: 16 with p2 3.0 overflow the 16-bit aggregation, so 8 (or lower p2).
    paths: 8
    # Hierarchy levels (census does not use the coarser levels unless band_margin is set).
    levels: 1
    # SGM small-jump penalty (normalised cost) [-].
    p1: 0.5
    # SGM large-jump penalty (normalised cost) [-].
    p2: 3.0
    # Left-right check threshold [height steps of 1.9 m].
    lr_threshold: 1.5
    # Cost-volume box filter [px, 0 = off]: an optical pair's per-pixel cost needs none.
    cost_filter_px: 0
