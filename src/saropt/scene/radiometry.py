"""Per-area strengths of what the SAR and the optical renderer share (area file
``radiometry:``).

The renderers' laws (:mod:`saropt.scene.sar_render`, :mod:`saropt.scene.optical_render`) are
fixed; an area scales how strongly the two images share the city's latents
(:mod:`saropt.scene.latent`), so that each synthetic pair can be tuned into the range of real
urban SAR-optical pairs (global correlation 0.09-0.25, MI 0.05-0.16 bits) for its own
geometry: a steep SAR over dense blocks (Berlin) shows more of the shared structure than a
shallow one and needs less of it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from saropt.errors import ConfigError

#: default sigma0 law coefficient K of flat roofs (sigma0 = K cos(theta_loc)^P) [-]
FLAT_ROOF_SIGMA0_K = 0.06


@dataclass(frozen=True)
class Radiometry:
    """Scales of the shared radiometry of one synthetic area.

    Attributes
    ----------
    shared_texture : multiplier of the std of the shared fine log texture in both renderers
        (roof structure, paving, lawn patterns both sensors see) [-].
    shared_coarse : multiplier of the correlation of the per-building and ground-cover
        factors with their shared latents in both renderers [-] (1 keeps the renderers'
        values, 0 makes them independent).
    flat_roof_sigma0 : coefficient K of the flat-roof sigma0 law [-].
    """

    shared_texture: float = 1.0
    shared_coarse: float = 1.0
    flat_roof_sigma0: float = FLAT_ROOF_SIGMA0_K

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and v >= 0):
                raise ConfigError(f"radiometry.{f.name} must be a number >= 0, got {v!r}",
                                  field=f"radiometry.{f.name}")
        if self.shared_coarse > 1:
            raise ConfigError("radiometry.shared_coarse scales a correlation: at most 1, got "
                              f"{self.shared_coarse}", field="radiometry.shared_coarse")

    @classmethod
    def from_area(cls, area: dict) -> "Radiometry":
        """From the area file's optional ``radiometry`` mapping (unknown keys refused)."""
        cfg = dict(area.get("radiometry") or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(cfg) - known)
        if unknown:
            raise ConfigError(f"unknown radiometry key(s) {unknown}; expected {sorted(known)}",
                              field=f"radiometry.{unknown[0]}")
        return cls(**{k: float(v) for k, v in cfg.items()})
