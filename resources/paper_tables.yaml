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

tables:
  - title: "Scene realism (Table 1 geometry; synthetic areas only)"
    rows:
      - {label: "SAR-optical intensity correlation", key: scene.correlation}
      - {label: "SAR-optical mutual information [bits]", key: scene.mutual_information_bits}
  - title: "Table 2: SAR RPC fit residuals [px]"
    rows:
      - {label: "VGCP row STD", key: sar_rpc.vgcp_row_std_px}
      - {label: "VGCP col STD", key: sar_rpc.vgcp_col_std_px}
      - {label: "check row STD", key: sar_rpc.check_row_std_px, paper: table2_check_std_min_px}
      - {label: "check col STD", key: sar_rpc.check_col_std_px, paper: table2_check_std_min_px}
      - {label: "check max", key: sar_rpc.check_max_px, paper: table2_check_max_px}
  - title: "Table 3: block adjustment of the optical RPC"
    rows:
      - {label: "bias row [px]", key: adjustment.bias_row_px, paper: table3_bias_row_px}
      - {label: "bias col [px]", key: adjustment.bias_col_px, paper: table3_bias_col_px}
      - {label: "STD bias row [px]", key: adjustment.bias_row_std_px}
      - {label: "STD bias col [px]", key: adjustment.bias_col_std_px}
      - {label: "tie points used", key: adjustment.tie_points_used}
  - title: "Table 4: check points (Eq. 44) [m]"
    rows:
      - {label: "RMSE before", key: adjustment.check_rmse_before_m, paper: table4_rmse_before_m}
      - {label: "RMSE after", key: adjustment.check_rmse_after_m, paper: table4_rmse_after_m}
  - title: "Epipolar curves (Figs 11-14) [px]"
    rows:
      - {label: "linear fit max |residual|", key: epipolar.linear_max_abs_px, paper: epipolar_linear_max_abs_px}
      - {label: "quadratic fit max |residual|", key: epipolar.quadratic_max_abs_px}
      - {label: "conjugacy max", key: epipolar.conjugacy_max_px}
      - {label: "slope difference max", key: epipolar.slope_diff_max}
  - title: "Matching (against the truth DSM; synthetic areas)"
    rows:
      - {label: "{cost}: valid fraction", key: "matching.{cost}.valid_fraction"}
      - {label: "{cost}: median |height error| [m]", key: "matching.{cost}.median_abs_height_error_m"}
  - title: "Table 5: accuracy per axis, original cloud [m]"
    rows:
      - {label: "{cost}: RMSE X", key: "accuracy.{cost}.rmse_xyz_m.0"}
      - {label: "{cost}: RMSE Y", key: "accuracy.{cost}.rmse_xyz_m.1"}
      - {label: "{cost}: RMSE Z", key: "accuracy.{cost}.rmse_xyz_m.2"}
  - title: "Table 6: distance to the LiDAR planes [m]"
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
