# Layout of results/tables.md and the paper's own numbers to show beside ours.
# Paper: Bagheri, Schmitt, d'Angelo, Zhu (2018), ISPRS J. Photogramm. Remote Sens. 146.
# Only numbers quoted in the project's issues are filled in; the rest stay empty rather
# than guessed. "munich"/"berlin" are the paper's study areas.
paper:
  table2_check_max_px: {munich: 1.2e-3, berlin: 1.2e-3}
  table2_check_std_min_px: {munich: 2.4e-4, berlin: 2.4e-4}
  table3_bias_col_px: {munich: -2.5}
  table3_bias_row_px: {munich: -0.5}
  table4_rmse_before_m: {munich: 1.36, berlin: 0.87}
  table4_rmse_after_m: {munich: 0.92, berlin: 0.75}
  epipolar_linear_max_abs_px: {munich: 0.25, berlin: 0.25}
  table6_q50_original_m: {munich: 1.89, berlin: 2.01}

# The project's figures before issue 13 (the study areas shared a random texture between the
# two renderers and had per-area radiometry keys): README default-run table at commit 36fc2b0
# (outputs unchanged to 8221e88); the window matchability of Munich measured on that scene
# (commit 8221e88) with saropt.matchability.
previous:
  label: "before #13"
  values:
    scene.correlation: {munich: 0.215, berlin: 0.199}
    scene.mutual_information_bits: {munich: 0.061, berlin: 0.082}
    scene.census_matchability: {munich: 0.977}
    scene.mi_matchability: {munich: 0.705}
    adjustment.bias_row_px: {munich: -0.533, berlin: 1.555}
    adjustment.bias_col_px: {munich: -2.499, berlin: -2.915}
    adjustment.check_rmse_before_m: {munich: 2.67, berlin: 3.39}
    adjustment.check_rmse_after_m: {munich: 0.63, berlin: 0.45}
    epipolar.linear_max_abs_px: {munich: 0.038, berlin: 0.068}
    accuracy.census.original.q50: {munich: 0.382, berlin: 0.771}
    accuracy.mi.original.q50: {munich: 2.88, berlin: 3.15}
    accuracy.mi_census.original.q50: {munich: 0.50, berlin: 1.06}
    accuracy.census.points: {munich: 880111, berlin: 781383}

notes:
  - >-
    Since issue 13 the synthetic study areas are as hard to match as real SAR-optical pairs:
    the two renderers share the scene (geometry, materials, objects) but no texture, each
    image shows the city at its own date (cars, roof objects, trees in or out of leaf, some
    buildings built, demolished or re-roofed), and one set of renderer laws serves every area.
    Before, a random texture that both images multiplied in let census find the true offset
    in 98 % of 48 px windows on Munich (real pairs: 0-29 %); the accuracy figures measured on
    those scenes said more about the scene than about the method. The figures below are
    measured on the new scenes, whatever they give. Where our median distance (Table 6) is
    above the paper's, the method falls behind the paper on pairs this hard: that is the state
    of the method and the starting point of a SAR-optical similarity (docs/realism.md).

# Each table: its title, an id (the report's results/report/{id}.html, captioned by
# workflow/report/table_{id}.rst) and its rows; "{cost}" in a row expands over the costs run.
tables:
  - title: "Scene realism (Table 1 geometry; synthetic areas only)"
    id: realism
    rows:
      - {label: "SAR-optical intensity correlation (real: 0.09-0.25)", key: scene.correlation}
      - {label: "SAR-optical mutual information [bits] (real: 0.05-0.16)", key: scene.mutual_information_bits}
      - {label: "census window matchability (real: 0.00-0.29; target <= 0.35)", key: scene.census_matchability}
      - {label: "MI window matchability (real: 0.11-0.71; target <= 0.60)", key: scene.mi_matchability}
      - {label: "share of SAR pixels seen by both", key: scene.both_visible_fraction}
      - {label: "all four in the band of real pairs", key: scene.realism.all_in_band}
      - {label: "DSM cells changed between the dates (> 0.5 m)", key: scene.change.dsm_changed_fraction}
  - title: "Table 2: SAR RPC fit residuals [px]"
    id: table2
    rows:
      - {label: "VGCP row STD", key: sar_rpc.vgcp_row_std_px}
      - {label: "VGCP col STD", key: sar_rpc.vgcp_col_std_px}
      - {label: "check row STD", key: sar_rpc.check_row_std_px, paper: table2_check_std_min_px}
      - {label: "check col STD", key: sar_rpc.check_col_std_px, paper: table2_check_std_min_px}
      - {label: "check max", key: sar_rpc.check_max_px, paper: table2_check_max_px}
  - title: "Table 3: block adjustment of the optical RPC"
    id: table3
    rows:
      - {label: "bias row [px]", key: adjustment.bias_row_px, paper: table3_bias_row_px}
      - {label: "bias col [px]", key: adjustment.bias_col_px, paper: table3_bias_col_px}
      - {label: "STD bias row [px]", key: adjustment.bias_row_std_px}
      - {label: "STD bias col [px]", key: adjustment.bias_col_std_px}
      - {label: "tie points used", key: adjustment.tie_points_used}
  - title: "Table 4: check points (Eq. 44) [m]"
    id: table4
    rows:
      - {label: "RMSE before", key: adjustment.check_rmse_before_m, paper: table4_rmse_before_m}
      - {label: "RMSE after", key: adjustment.check_rmse_after_m, paper: table4_rmse_after_m}
  - title: "Epipolar curves (Figs 11-14) [px]"
    id: epipolar
    rows:
      - {label: "linear fit max |residual|", key: epipolar.linear_max_abs_px, paper: epipolar_linear_max_abs_px}
      - {label: "quadratic fit max |residual|", key: epipolar.quadratic_max_abs_px}
      - {label: "conjugacy max", key: epipolar.conjugacy_max_px}
      - {label: "slope difference max", key: epipolar.slope_diff_max}
  - title: "Matching (against the truth DSM; synthetic areas)"
    id: matching
    rows:
      - {label: "{cost}: valid fraction", key: "matching.{cost}.valid_fraction"}
      - {label: "{cost}: median |height error| [m]", key: "matching.{cost}.median_abs_height_error_m"}
  - title: "Table 5: accuracy per axis, original cloud [m]"
    id: table5
    rows:
      - {label: "{cost}: RMSE X", key: "accuracy.{cost}.rmse_xyz_m.0"}
      - {label: "{cost}: RMSE Y", key: "accuracy.{cost}.rmse_xyz_m.1"}
      - {label: "{cost}: RMSE Z", key: "accuracy.{cost}.rmse_xyz_m.2"}
  - title: "Table 6: distance to the LiDAR planes [m]"
    id: table6
    rows:
      - {label: "{cost}: points", key: "accuracy.{cost}.points"}
      - {label: "{cost}: original q25", key: "accuracy.{cost}.original.q25"}
      - {label: "{cost}: original q50", key: "accuracy.{cost}.original.q50", paper: table6_q50_original_m}
      - {label: "{cost}: original q75", key: "accuracy.{cost}.original.q75"}
      - {label: "{cost}: original mean", key: "accuracy.{cost}.original.mean"}
      - {label: "{cost}: filtered q50", key: "accuracy.{cost}.filtered.q50"}
      - {label: "{cost}: filtered mean", key: "accuracy.{cost}.filtered.mean"}
      - {label: "{cost}: SRTM q50", key: "accuracy.{cost}.srtm.q50"}
      - {label: "{cost}: SRTM mean", key: "accuracy.{cost}.srtm.mean"}
