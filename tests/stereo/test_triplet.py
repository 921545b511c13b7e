"""Real stereo beyond the tuned pair (issue 20): three views, s2p's cases, the matcher-free check.

Synthetic layer: affine cameras of a tri-stereo acquisition (reference near nadir, one
secondary looking forward, one backward) whose reference carries a pointing error along
the track. Each pair's heights are then off by that error over its parallax per metre, with
opposite signs; the three-view intersection and the pair of the two secondaries are not.
Real layer: s2p's Pleiades triplet, where exactly that happens (img_02, 0.54 px).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from tests.conftest import REPO_ROOT, shared_file

from saropt.errors import InputError
from saropt.geodesy import lonlat_to_utm, utm_to_lonlat
from saropt.sensors.base import SensorModel
from saropt.stereo.case_files import case_files, case_present, discover_cases, write_case_absent
from saropt.stereo.multiview import conjugate_pixels, multiview_height_map
from saropt.stereo.tracks import sparse_height_check, tracks

EPSG = 32631  # UTM 31N, the s2p triplet's zone
E0, N0 = 698_000.0, 4_793_000.0  # top-left of the synthetic image [m]
GSD_M = 0.5
#: parallax of the secondaries along rows [px / m] (s2p's triplet: +0.227 and -0.222)
K_FORWARD, K_BACKWARD = 0.227, -0.222
#: the reference's pointing error along rows, unknown to its model [px] (s2p's img_02: 0.54)
ALONG_PX = 0.54
#: affine cameras: least squares and interpolation exact up to float rounding [m]
EXACT_M = 1e-3


class AffineCamera(SensorModel):
    """row = (N0 - n) / gsd + kr * h + dr, col = (e - E0) / gsd + dc (UTM 31N), exact inverse."""

    def __init__(self, kr: float, dr: float = 0.0, dc: float = 0.0):
        self.kr, self.dr, self.dc = kr, dr, dc
        self.height_range = (0.0, 300.0)
        self.height_off = 150.0

    def project(self, lon, lat, h, **_):
        e, n = lonlat_to_utm(lon, lat, EPSG)
        h = np.asarray(h, float)
        return (N0 - n) / GSD_M + self.kr * h + self.dr, (e - E0) / GSD_M + self.dc + 0.0 * h

    def localize(self, row, col, h, **_):
        h = np.asarray(h, float)
        n = N0 - (np.asarray(row, float) - self.dr - self.kr * h) * GSD_M
        e = E0 + (np.asarray(col, float) - self.dc) * GSD_M + 0.0 * h
        return utm_to_lonlat(e, n, EPSG)


def surface(r, c):
    """True heights [m] of the ground seen by reference pixel (r, c) (its true ray)."""
    return 150.0 + 0.2 * r - 0.1 * c


def tri_stereo(shape=(20, 30)):
    """The reference model (without its error), both secondaries, and each pair's height
    map in closed form: the pair's rays meet at h_true - ALONG_PX / k (row of the model's
    ray y' = r, the secondary's conjugate at y + k h_true with y = r - ALONG_PX)."""
    ref = AffineCamera(0.0)
    secs = [AffineCamera(K_FORWARD), AffineCamera(K_BACKWARD)]
    r, c = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    h_true = surface(r, c)
    maps = [h_true - ALONG_PX / k for k in (K_FORWARD, K_BACKWARD)]
    return ref, secs, h_true, maps


def test_pair_heights_flip_sign_and_three_views_cancel_the_reference_error():
    ref, secs, h_true, maps = tri_stereo()
    # the pairs, as a cross-curve correction leaves them: -2.38 m and +2.43 m
    assert np.allclose(maps[0] - h_true, -ALONG_PX / K_FORWARD)
    assert np.allclose(maps[1] - h_true, ALONG_PX / -K_BACKWARD)
    height, info = multiview_height_map(ref, secs, maps)
    # three rays: the two secondaries agree, the reference ray is out-voted (the error
    # spreads as a horizontal shift, the height stays): nearly exact for K_FORWARD ~ -K_BACKWARD
    k1, k3 = K_FORWARD, K_BACKWARD
    # least squares in (u = row shift, h error e): (u - d)^2 + (u + k1 e)^2 + (u + k3 e)^2
    a = np.array([[3.0, k1 + k3], [k1 + k3, k1 ** 2 + k3 ** 2]])
    u, e = np.linalg.solve(a, [ALONG_PX, 0.0])
    assert np.allclose(height - h_true, e, atol=EXACT_M)
    assert abs(e) < 0.05 * ALONG_PX / K_FORWARD
    assert info["views"] == 3 and info["pixels"] == h_true.size
    # the reference's residual is along rows and is two thirds of its error
    assert info["median_residual_rowcol_px"][0][0] == pytest.approx(ALONG_PX - u, abs=1e-3)
    assert abs(info["median_residual_rowcol_px"][0][1]) < 1e-3


def test_multiview_needs_the_views_it_is_asked_for():
    ref, secs, h_true, maps = tri_stereo((6, 6))
    gap = maps[1].copy()
    gap[0, :] = np.nan  # the backward pair did not match the first row
    height, info = multiview_height_map(ref, secs, [maps[0], gap])
    assert np.isnan(height[0]).all() and np.isfinite(height[1:]).all()
    height2, info2 = multiview_height_map(ref, secs, [maps[0], gap], min_views=2)
    # the first row from the forward pair alone keeps that pair's offset
    assert np.allclose(height2[0], maps[0][0], atol=EXACT_M)
    assert info2["pixels"] == 36 and info["pixels"] == 30
    with pytest.raises(InputError, match="min_views"):
        multiview_height_map(ref, secs, maps, min_views=4)
    with pytest.raises(InputError, match="same number"):
        multiview_height_map(ref, secs[:1], maps)


def test_conjugate_pixels_are_the_secondary_projection_at_the_pair_height():
    ref, secs, h_true, maps = tri_stereo((4, 5))
    r, c = np.mgrid[0:4, 0:5].astype(float)
    qr, qc = conjugate_pixels(ref, secs[0], r, c, maps[0])
    assert np.allclose(qr, r + K_FORWARD * maps[0]) and np.allclose(qc, c)
    qr, _ = conjugate_pixels(ref, secs[0], r, c, np.full(r.shape, np.nan))
    assert np.isnan(qr).all()


def test_sparse_check_puts_the_error_on_the_reference():
    """Tracks triangulated by every combination of views against a peer DSM at the truth:
    the pairs with the reference are off by -+ALONG_PX / k, the pair without it is not."""
    cams = [AffineCamera(0.0), AffineCamera(K_FORWARD), AffineCamera(K_BACKWARD)]
    rng = np.random.default_rng(20)
    rc = rng.uniform(20, 380, (200, 2))
    h_flat = 150.0
    y = rc[:, 0] - ALONG_PX  # true rows of the ground points
    track = [rc, np.stack([y + K_FORWARD * h_flat, rc[:, 1]], 1),
             np.stack([y + K_BACKWARD * h_flat, rc[:, 1]], 1)]
    dsm = np.full((420, 420), h_flat)
    transform = (E0 - 5.0, GSD_M, 0.0, N0 + 5.0, 0.0, -GSD_M)
    out = sparse_height_check(cams, track, ["ref", "fwd", "bwd"], dsm, transform, EPSG)
    assert out["ref+fwd"]["vs_peer"]["median_diff_m"] == pytest.approx(-ALONG_PX / K_FORWARD, abs=EXACT_M)
    assert out["ref+bwd"]["vs_peer"]["median_diff_m"] == pytest.approx(ALONG_PX / -K_BACKWARD, abs=EXACT_M)
    assert abs(out["fwd+bwd"]["vs_peer"]["median_diff_m"]) < EXACT_M
    assert out["ref+fwd+bwd"]["tracks"] == 200
    resid = out["ref+fwd+bwd"]["median_residual_rowcol_px"]
    assert resid["ref"][0] > 0.3 and abs(resid["ref"][1]) < 1e-3


def test_tracks_are_reference_keypoints_matched_in_every_image():
    from scipy.ndimage import gaussian_filter, shift

    rng = np.random.default_rng(7)
    ref = gaussian_filter(rng.normal(size=(220, 220)), 2.0)
    a, b = shift(ref, (3.0, -2.0), order=1), shift(ref, (-4.0, 1.0), order=1)
    t = tracks(ref[10:-10, 10:-10], [a[10:-10, 10:-10], b[10:-10, 10:-10]])
    assert len(t) == 3 and len(t[0]) >= 20 and all(len(x) == len(t[0]) for x in t)
    assert np.allclose(np.median(t[1] - t[0], axis=0), (3.0, -2.0), atol=0.1)
    assert np.allclose(np.median(t[2] - t[0], axis=0), (-4.0, 1.0), atol=0.1)


# ------------------------------------------------------------------ the case files


def _fake_case(root, case="scene", images=("a.tif", "b.tif")):
    (root / f"input_{case}").mkdir(parents=True)
    (root / "expected_output" / case).mkdir(parents=True)
    (root / f"input_{case}" / "config.json").write_text(
        json.dumps({"images": [{"img": i} for i in images]}))
    (root / "expected_output" / case / "dsm.tif").write_bytes(b"")
    return root


def test_cases_are_discovered_and_their_files_named(tmp_path):
    _fake_case(tmp_path)
    (tmp_path / "input_nodsm").mkdir()
    (tmp_path / "input_nodsm" / "config.json").write_text("{}")
    assert discover_cases(tmp_path) == ["scene"]
    assert discover_cases(tmp_path / "nowhere") == []
    assert case_present(tmp_path, "scene") and not case_present(tmp_path, "nodsm")
    with pytest.raises(InputError, match="a.tif"):
        case_files(tmp_path, "scene")  # the images themselves are missing
    for name in ("a.tif", "b.tif"):
        (tmp_path / "input_scene" / name).write_bytes(b"")
    files = case_files(tmp_path, "scene")
    assert files["names"] == ["a", "b"] and files["images"][0].name == "a.tif"


def test_a_case_with_one_image_is_refused(tmp_path):
    _fake_case(tmp_path, images=("a.tif",))
    with pytest.raises(InputError, match="images"):
        case_files(tmp_path, "scene")


def test_an_absent_case_is_reported_plainly(tmp_path):
    out = write_case_absent(tmp_path / "nowhere", "triplet", tmp_path / "c.json")
    got = json.loads((tmp_path / "c.json").read_text())
    assert got == out and got["status"] == "data_absent" and "input_triplet" in got["message"]


@pytest.mark.workflow
def test_validation_target_skips_absent_cases(tmp_path):
    """From a folder without ../shared: every s2p case goes to s2p_case_absent."""
    res = subprocess.run(
        [sys.executable, "-m", "snakemake", "--snakefile", str(REPO_ROOT / "Snakefile"),
         "--directory", str(tmp_path), "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
         "-n", "validation", "--config", f"area_dir={REPO_ROOT / 'config' / 'areas'}"],
        capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "s2p_case_absent" in res.stdout and "validate_s2p_case " not in res.stdout
    assert "results/validation/s2p_triplet/comparison.json" in res.stdout


# ------------------------------------------------------------------ s2p's real triplet


def _s2p(*parts):
    return shared_file("stereo", "s2p", *parts)


def test_s2p_triplet_offset_is_img_02s_pointing_without_a_dense_matcher():
    """The matcher-free check (issue 20): SIFT tracks in the three images, raw RPCs. The
    pairs with img_02 sit -+2.4 m from s2p's DSM, the pair without it and all three rays
    within 0.1 m, and img_02 carries the along-track residual."""
    from saropt.io.raster import read_raster
    from saropt.stereo.validation import roi_window

    cfg = json.loads(_s2p("input_triplet", "config.json").read_text())
    names = [i["img"][:-4] for i in cfg["images"]]
    assert names[0] == "img_02"
    _, full = read_raster(_s2p("input_triplet", "img_02.tif"))
    ref_img, ref_meta = read_raster(_s2p("input_triplet", "img_02.tif"),
                                    window=roi_window(cfg["roi"], full["shape"]))
    secs = [read_raster(_s2p("input_triplet", f"{n}.tif")) for n in names[1:]]
    dsm, meta = read_raster(_s2p("expected_output", "triplet", "dsm.tif"))
    t = tracks(ref_img, [s[0] for s in secs])
    out = sparse_height_check([ref_meta["rpc"]] + [s[1]["rpc"] for s in secs], t, names,
                              dsm, meta["transform"], meta["crs"].to_epsg())
    dz = {k: v["vs_peer"]["median_diff_m"] for k, v in out.items()}
    assert dz["img_02+img_01"] < -2.0 and dz["img_02+img_03"] > 2.0  # measured -2.38, +2.41
    assert abs(dz["img_01+img_03"]) < 0.1 and abs(dz["img_02+img_01+img_03"]) < 0.1
    resid = out["img_02+img_01+img_03"]["median_residual_rowcol_px"]
    assert resid["img_02"][0] > 0.25 and abs(resid["img_02"][1]) < 0.1  # measured 0.36, -0.04


@pytest.mark.slow  # 75 s on 2 shared cores, 150 s under load
def test_s2p_triplet_three_view_dsm_meets_the_target(shared_data, tmp_path):
    from saropt.config import load_yaml, validate_config
    from saropt.stereo.case_files import validate_s2p_case_files

    _s2p("input_triplet", "img_03.tif")
    cfg = validate_config(load_yaml(REPO_ROOT / "config" / "config.yaml"),
                          REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml")
    outputs = {"comparison": tmp_path / "comparison.json", "dsm": tmp_path / "dsm.tif",
               "pairs": tmp_path / "pairs", "figure": tmp_path / "dsm_difference.png"}
    got = validate_s2p_case_files(str(shared_data / "stereo" / "s2p"), "triplet", outputs,
                                  matching_cfg=cfg["matching"], validation_cfg=cfg["validation"])
    assert got["comparison"]["target"]["met"], got["comparison"]  # measured 0.375 m
    pairs = {k: v["comparison"]["median_diff_m"] for k, v in got["pairs"].items()}
    assert pairs["img_01"] < -2.0 and pairs["img_03"] > 2.0  # measured -2.37, +2.32
    assert (tmp_path / "pairs" / "dsm_img_01.tif").is_file() and outputs["figure"].is_file()
    from saropt.io.raster import read_raster

    arr, meta = read_raster(outputs["dsm"])
    assert meta["crs"].to_epsg() == 32631 and arr.shape == (855, 865)
    assert meta["tags"]["VERTICAL_DATUM"] == "WGS84_ELLIPSOID"
