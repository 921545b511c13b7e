"""The matcher's cost scale and aggregation width: constants only, no numba, so start-up
checks (:mod:`saropt.config_checks`) can read them without importing the kernels."""

#: normalised cost of the worst match [cost units]; 16 paths x (COST_SCALE + P2) < 65536
COST_SCALE = 1024
#: largest value of the uint16 SGM aggregation [cost units]
UINT16_MAX = 65535


def aggregation_overflows(paths: int, p2: float) -> bool:
    """True when ``paths`` SGM paths of the worst cost plus the jump penalty ``p2`` (on the
    normalised scale, as in the config) can exceed the uint16 aggregation."""
    return paths * (COST_SCALE + int(round(p2 * COST_SCALE))) > UINT16_MAX
