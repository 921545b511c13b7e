"""saropt.plots.evaluation_files (rule plot_evaluation) loads each figure's members only
(issue 8): its PNGs equal, byte for byte, those drawn from every member of every cost loaded
at once."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from saropt.plots import evaluation as figs
from saropt.plots.evaluation_files import load_members, plot_evaluation_files

COSTS = ("census", "mi")


def _write_inputs(tmp_path):
    rng = np.random.default_rng(0)
    paths, accs = [], []
    for i, cost in enumerate(COSTS):
        n = 3000 + 500 * i
        rows, cols = rng.integers(0, 60, n).astype(np.int32), rng.integers(0, 90, n).astype(np.int32)
        xyz = np.column_stack([690_000 + cols * 0.5, 5_334_000 + rows * 0.8,
                               520 + rng.normal(0, 5, n)])
        d = rng.normal(0, 1.5, n)
        inside = rng.random(n) < 0.9
        d[~inside] = np.nan
        comps = d[:, None] * np.array([0.1, 0.2, 0.97])
        path = tmp_path / f"{cost}.npz"
        np.savez_compressed(path, xyz=xyz, sar_row=rows, sar_col=cols, distance=d,
                            components=comps, inside=inside,
                            filtered_distance=d[inside][: n // 2],
                            srtm_distance=rng.normal(2, 3, inside.sum()))
        acc = {s: {q: float(rng.random()) for q in ("q25", "q50", "q75", "mean")}
               for s in ("original", "filtered", "srtm")}
        (tmp_path / f"{cost}.json").write_text(json.dumps(acc))
        paths.append(path)
        accs.append(tmp_path / f"{cost}.json")
    return paths, accs


def _whole_load_figures(out, paths, accs, thr):
    """The figures as the rule script drew them before: dict(np.load) of every cost at once."""
    dist = {c: dict(np.load(p)) for c, p in zip(COSTS, paths)}
    acc = {c: json.loads(Path(p).read_text()) for c, p in zip(COSTS, accs)}
    out.mkdir()
    figs.plot_point_clouds(out / "fig17_point_clouds.png", {c: d["xyz"] for c, d in dist.items()})
    figs.plot_histograms(out / "fig18_histograms.png",
                         {c: {"original": d["distance"]} for c, d in dist.items()},
                         "Distance to the LiDAR planes, original clouds")
    figs.plot_histograms(out / "fig19_histograms_filtered.png",
                         {c: {"SRTM-filtered": d["filtered_distance"], "SRTM": d["srtm_distance"]}
                          for c, d in dist.items()},
                         "Distance to the LiDAR planes after SRTM filtering, and of SRTM")
    figs.plot_near_points(out / "fig20_within_1m_image.png",
                          {c: {"u": d["sar_col"], "v": d["sar_row"], "distance": d["distance"]}
                           for c, d in dist.items()}, thr, geometry="image")
    figs.plot_near_points(out / "fig21_within_1m_map.png",
                          {c: {"u": d["xyz"][:, 0], "v": d["xyz"][:, 1], "distance": d["distance"]}
                           for c, d in dist.items()}, thr, geometry="map")
    figs.plot_costs_compared(out / "fig22_costs_compared.png", acc)


def test_per_figure_loading_draws_the_same_pngs(tmp_path):
    paths, accs = _write_inputs(tmp_path)
    out = tmp_path / "figures"
    plot_evaluation_files({"distances": [str(p) for p in paths], "accuracy": [str(p) for p in accs]},
                          {"figures": str(out)}, costs=list(COSTS), near_threshold_m=1.0)
    want = tmp_path / "want"
    _whole_load_figures(want, paths, accs, 1.0)
    names = sorted(p.name for p in want.glob("*.png"))
    assert names == sorted(p.name for p in out.glob("*.png")) and len(names) == 6
    for name in names:
        assert (out / name).read_bytes() == (want / name).read_bytes(), name
    # the loader gives only the members asked for, with their values
    got = load_members(paths, COSTS, ("sar_row", "distance"))
    assert list(got["mi"]) == ["sar_row", "distance"]
    with np.load(paths[1]) as npz:
        np.testing.assert_array_equal(got["mi"]["distance"], npz["distance"])
