"""Figs 7-8 of the study areas: large images are thinned for display (saropt.plots.scene)."""

import numpy as np

from saropt.plots.scene import DISPLAY_MAX_PX, _display, plot_pair_in_sar, plot_scene_images


def test_display_thins_large_images_and_keeps_their_pixel_extent():
    a = np.arange(4000 * 3100, dtype=np.float32).reshape(4000, 3100)
    shown, ext = _display(a)
    assert max(shown.shape) <= DISPLAY_MAX_PX and shown[1, 1] == a[3, 3]
    assert ext == (-0.5, 3099.5, 3999.5, -0.5)
    small = np.ones((100, 80))
    assert _display(small)[0].shape == (100, 80)


def test_scene_figures_are_written(tmp_path):
    rng = np.random.default_rng(0)
    sar = rng.gamma(1.0, 1.0, (1800, 1600)).astype(np.float32)
    opt = rng.random((2100, 1700)).astype(np.float32)
    dsm = rng.random((3100, 2900)).astype(np.float32)
    plot_scene_images(tmp_path / "fig7.png", sar, opt, dsm, dsm_extent=(0, 1450, 0, 1550))
    mask = np.zeros(sar.shape, np.uint8)
    mask[:, :400] = 1  # 25 % seen, the title's share comes from every pixel
    plot_pair_in_sar(tmp_path / "fig8.png", sar, opt[:1800, :1600], mask, dsm[:1800, :1600])
    for name in ("fig7.png", "fig8.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
