"""saropt.plots (the package's helpers): map axes whose easting / northing tick labels do
not overlap (issue 17 item 5: Figs 7, 17, 21 had six-digit eastings run into each other and
a "1e6" offset on the northing)."""

import numpy as np
import pytest

from saropt.plots import MAP_MAX_TICKS, map_axes, plt

#: UTM extents of the shipped areas' panels [m]: (x0, x1, y0, y1)
EXTENTS = [(690_080.0, 690_410.0, 5_334_880.0, 5_335_240.0),  # tiny
           (689_000.0, 691_600.0, 5_333_000.0, 5_336_100.0)]  # an area of a few km


@pytest.mark.parametrize("extent", EXTENTS)
@pytest.mark.parametrize("width_in", [4.0, 5.0])
def test_map_tick_labels_are_plain_and_apart(extent, width_in):
    fig, ax = plt.subplots(figsize=(width_in, 4.5), layout="constrained")
    x0, x1, y0, y1 = extent
    ax.scatter(np.linspace(x0, x1, 50), np.linspace(y0, y1, 50), s=1)
    ax.set_aspect("equal")
    map_axes(ax)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    assert ax.xaxis.get_offset_text().get_text() == ""
    assert ax.yaxis.get_offset_text().get_text() == ""
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("easting [m]", "northing [m]")
    shown = [t for t in ax.get_xticklabels() if t.get_text()]
    lo, hi = ax.get_xlim()
    inside = [t for t in shown if lo <= t.get_position()[0] <= hi]
    assert 2 <= len(inside) <= MAP_MAX_TICKS + 1
    boxes = sorted((t.get_window_extent(renderer) for t in inside), key=lambda b: b.x0)
    for left, right in zip(boxes, boxes[1:]):
        assert left.x1 < right.x0, [t.get_text() for t in inside]
    # plain metres, not offsets or scientific notation
    assert all(t.get_text().replace("\u2212", "-").lstrip("-").isdigit() for t in inside)
    plt.close(fig)
