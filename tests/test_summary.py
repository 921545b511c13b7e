"""saropt.summary: run measurements leave summary.json for runtime.json."""

from saropt.summary import split_runtime


def test_summary_split_keeps_results_and_moves_run_measurements():
    summary = {"area": "a", "preprocess": {"seconds": 2.5, "shape": [3, 4]},
               "scene": {"generation_seconds": 1.0, "generation_peak_memory_mb": 40.0,
                         "realism": {"corr": 0.1}},
               "matching": {"census": {"seconds": 3.0, "matched_share": 0.4}}}
    result, runtime = split_runtime(summary)
    assert result == {"area": "a", "preprocess": {"shape": [3, 4]}, "scene": {"realism": {"corr": 0.1}},
                      "matching": {"census": {"matched_share": 0.4}}}
    assert runtime == {"preprocess": {"seconds": 2.5},
                       "scene": {"generation_seconds": 1.0, "generation_peak_memory_mb": 40.0},
                       "matching": {"census": {"seconds": 3.0}}}
