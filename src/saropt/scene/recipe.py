"""Consistency checks of a study-area recipe beyond what the JSON schema can say.

The schema (``workflow/schemas/area.schema.yaml``) catches unknown keys, wrong types and
out-of-range values (an off-nadir angle beyond 60 deg, ...). :func:`check_area` adds the
checks that relate keys: ranges whose minimum exceeds their maximum, block-type shares that
sum to zero, and sensors that would not both see the study sub-scene (an image aimed farther
from the study centre than its margin leaves part of the sub-scene outside it).
"""

from __future__ import annotations

import numpy as np

from saropt.errors import ConfigError


def check_area(area: dict, source=None) -> None:
    """Raise :class:`ConfigError` naming the field when the area cannot be generated."""
    src = source or area.get("name") or "area"
    if area.get("kind") != "synthetic":
        return
    city = area["city"]
    for key in ("block_size_m", "street_width_m", "building_height_m"):
        lo, hi = city[key]
        if lo > hi:
            raise ConfigError(f"range [{lo}, {hi}]: minimum exceeds maximum", path=src,
                              field=f"city.{key}")
    shares = [city[k] for k in ("perimeter_fraction", "detached_fraction",
                                "commercial_fraction", "park_fraction")]
    if sum(shares) <= 0:
        raise ConfigError("block-type fractions sum to 0; expected at least one positive",
                          path=src, field="city.perimeter_fraction")
    opt = area["optical"]
    if opt["rpc_height_min_m"] >= opt["rpc_height_max_m"]:
        raise ConfigError("rpc_height_min_m must be below rpc_height_max_m", path=src,
                          field="optical.rpc_height_min_m")
    margin = float(area["study"]["image_margin_m"])
    for sensor in ("sar", "optical"):
        off = float(np.hypot(*area[sensor]["aim_offset_m"]))
        if off > margin:
            raise ConfigError(
                f"the {sensor} image is centred {off:.0f} m from the study centre but extends "
                f"only {margin:.0f} m beyond the {area['study']['rows']} x "
                f"{area['study']['cols']} px sub-scene: the SAR and optical images would not "
                f"both see the study area (expected |aim_offset_m| <= study.image_margin_m)",
                path=src, field=f"{sensor}.aim_offset_m")
