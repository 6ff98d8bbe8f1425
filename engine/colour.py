"""Colour: three bands (linear sRGB / ITU-R BT.709 primaries) and their photometric weights.

Luminous flux is radiant flux weighted by the luminous efficiency curve V(λ), which is
the CIE 1931 ȳ(λ) colour-matching function: every photometric quantity (lx, cd/m², lm)
is the CIE Y of the light. A material's RGB reflectance and transmittance, and a light
source's RGB colour, are given in linear RGB with the ITU-R BT.709 primaries (the
primaries and D65 white of sRGB, IEC 61966-2-1). The Y of linear RGB (r, g, b) is the
middle row of the BT.709 RGB → XYZ matrix (ITU-R BT.709-6, item 3.3; IEC 61966-2-1:1999,
eq. 5):

    Y = 0.2126 r + 0.7152 g + 0.0722 b                 (``Y_WEIGHTS``; they sum to 1)

so equal bands (a grey) have Y equal to each band, and light of equal bands is the white
of these primaries (D65).

- **Materials**: ``reflectance_rgb`` / ``transmittance_rgb`` give ρ_c, τ_c per band c;
  the photometric ``reflectance`` / ``transmittance`` is then Y(ρ_c) (what a grey
  engine, a picture's grey or a report use).
- **Sources** (luminaires, the sky with its sun and ground light): ``colour`` is a
  chromaticity only: band factors k_c = colour_c / Y(colour), so Σ_c w_c k_c = 1 and
  the photometric quantity given (lm, cd, lx) stays exactly the photometric quantity.
- **The solve** runs once per band on the same form factors with ρ_c and the sources
  scaled by k_c (light is linear in its sources); every photometric output is
  Σ_c w_c X_c.

Spectral (sampled) reflectances are not supported: they would be reduced to these
bands with the CIE 1931 colour-matching functions, which this module does not carry.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

BANDS = ("r", "g", "b")
"""Band names: red, green, blue (linear BT.709 / sRGB primaries)."""

Y_WEIGHTS = np.array([0.2126, 0.7152, 0.0722])
"""CIE Y of the BT.709 primaries per unit band value (ITU-R BT.709-6 item 3.3; IEC
61966-2-1:1999 eq. 5): photometric = Σ_c w_c × band c."""

WHITE = (1.0, 1.0, 1.0)


def luminance_y(rgb: Sequence[float] | np.ndarray) -> float | np.ndarray:
    """CIE Y of linear BT.709 RGB [same unit as rgb]: 0.2126 r + 0.7152 g + 0.0722 b.

    rgb : (3,) or (..., 3) float; returns a float or (...,) array."""
    v = np.asarray(rgb, dtype=float)
    y = v @ Y_WEIGHTS
    return float(y) if np.ndim(y) == 0 else y


def source_factors(colour: Sequence[float] | None) -> np.ndarray:
    """(3,) band factors k_c = colour_c / Y(colour) of a light source's colour [-], so
    Σ_c w_c k_c = 1 (the photometric quantity given is unchanged); white for None."""
    if colour is None:
        return np.ones(3)
    c = np.asarray(colour, dtype=float)
    return c / luminance_y(c)


def band_values(grey: float, rgb: Sequence[float] | None) -> np.ndarray:
    """(3,) band values of a material property: ``rgb`` when given, else the grey value
    in every band."""
    return np.asarray(rgb, dtype=float) if rgb is not None else np.full(3, float(grey))


def _sky_colour(scene):
    return getattr(scene.sky, "colour", None) if scene.sky is not None else None


def is_coloured(scene) -> bool:
    """True when any band differs from another: a material's RGB reflectance or
    transmittance with unequal bands, or a source colour other than white. A scene
    that is grey in every band takes the grey path and gives exactly its numbers."""
    for m in scene.materials.values():
        for rgb in (m.reflectance_rgb, m.transmittance_rgb):
            if rgb is not None and len(set(rgb)) > 1:
                return True
    colours = [getattr(lum, "colour", None) for lum in scene.luminaires] + [_sky_colour(scene)]
    return any(c is not None and len(set(c)) > 1 for c in colours)


def band_scene(scene, band: int):
    """The grey scene of one band: every material with ρ_c, τ_c (``band`` 0, 1, 2 for
    r, g, b); sources, geometry and settings unchanged (their colour is applied to the
    direct light afterwards, ``scale_direct``)."""
    materials = {}
    for name, m in scene.materials.items():
        rho = band_values(m.reflectance, m.reflectance_rgb)[band]
        tau = band_values(m.transmittance, m.transmittance_rgb)[band]
        materials[name] = m.model_copy(
            update={
                "reflectance": float(rho),
                "transmittance": float(tau),
                "reflectance_rgb": None,
                "transmittance_rgb": None,
            }
        )
    return scene.model_copy(update={"materials": materials})


def group_factors(scene) -> dict[str, np.ndarray]:
    """(3,) band factors [-] of each source group by component name: "sky" and "sun"
    take the sky's colour (one daylight colour: sky vault, sun and the ground they
    light), each luminaire group its luminaires' colour (one colour per group, checked
    by the scene)."""
    sky = source_factors(_sky_colour(scene))
    out = {"sky": sky, "sun": sky}
    for lum in scene.luminaires:
        out.setdefault(getattr(lum, "group", None) or lum.name, source_factors(getattr(lum, "colour", None)))
    return out


# ------------------------------------------------------------- linear combinations


def _linear_types():
    from .daylight import DaylightDirect
    from .energy import Energy
    from .sources.daylight import Daylight
    from .sources.groups import Component, DirectLight

    return (Component, DirectLight, Daylight, DaylightDirect, Energy)


def combine(objects: Sequence, weights: Sequence[float]):
    """Σ_k w_k × object_k, field by field, for the light's linear artefacts (numbers,
    arrays, dicts and tuples of them, and the dataclasses DirectLight, Component,
    Daylight, DaylightDirect, Energy). Anything else (names, a prepared sky) is taken
    from the first object. Energy's ``balance_error`` is recomputed from the sums;
    DaylightDirect's ground paths per unit luminance are geometry (``_ground_paths``)."""
    first = objects[0]
    if isinstance(first, np.ndarray):
        return sum(w * o for w, o in zip(weights, objects, strict=True))
    if isinstance(first, bool) or first is None or isinstance(first, str):
        return first
    if isinstance(first, int | float | np.floating):
        return float(sum(w * o for w, o in zip(weights, objects, strict=True)))
    if isinstance(first, dict):
        return {k: combine([o[k] for o in objects], weights) for k in first}
    if isinstance(first, tuple) and not dataclasses.is_dataclass(first):
        return tuple(combine([o[k] for o in objects], weights) for k in range(len(first)))
    types = _linear_types()
    if isinstance(first, types):
        values = {
            f.name: combine([getattr(o, f.name) for o in objects], weights) for f in dataclasses.fields(first)
        }
        if isinstance(first, types[3]):  # DaylightDirect
            values |= _ground_paths(objects, weights)
        if isinstance(first, types[-1]):  # Energy
            e = values["emitted_lm"]
            values["balance_error"] = (e - values["absorbed_lm"] - values["escaped_lm"]) / e if e > 0 else 0.0
        return type(first)(**values)
    return first


GROUND_PATHS = ("ground_via", "ground_open")
"""DaylightDirect's ground paths per unit ground luminance [lx per cd/m²]: geometry, not
light, so not linear in the sources (``_ground_paths``)."""


def _ground_paths(objects: Sequence, weights: Sequence[float]) -> dict[str, np.ndarray]:
    """The ground paths G [lx per cd/m²] of Σ_k w_k × DaylightDirect_k.

    The ground's illuminance is L_g × G (L_g = ground_sky_cd_m2 + ground_sun_cd_m2, one
    colour for sky and sun: ``group_factors``), a product, so G cannot be summed like the
    illuminances: the combination's G is the luminance-weighted mean Σ w_k L_k G_k / Σ w_k L_k,
    which makes its L_g × G exactly Σ w_k L_k G_k. One object scaled by k (a band's factor
    k_c) keeps its G: its ground light scales by k, not k². With no ground luminance the
    weights alone are used (the ground then gives nothing either way)."""
    lum = np.array([o.ground_sky_cd_m2 + o.ground_sun_cd_m2 for o in objects]) * np.asarray(weights, float)
    w = lum if lum.sum() != 0 else np.asarray(weights, float)
    w = w / w.sum() if w.sum() != 0 else np.full(len(objects), 1.0 / len(objects))
    return {
        name: sum(wk * getattr(o, name) for wk, o in zip(w, objects, strict=True)) for name in GROUND_PATHS
    }


def scale_direct(direct, factors: dict[str, np.ndarray], band: int):
    """The direct light of one band [lx, lm]: each source group's Component times its
    band factor k_c, the daylight times the sky's, the luminaire totals per group.

    direct : engine.sources.groups.DirectLight of white sources; factors : from
    ``group_factors``; band : 0, 1, 2."""
    comps = tuple(combine([c], [factors[c.name][band]]) for c in direct.components)
    lum = [c for c in direct.components if c.kind == "luminaires"]
    k = [factors[c.name][band] for c in lum]
    day = direct.daylight
    return dataclasses.replace(
        direct,
        components=comps,
        daylight=None if day is None else combine([day], [factors["sky"][band]]),
        luminaire_flux_lm=float(sum(kc * c.flux_lm for kc, c in zip(k, lum, strict=True))),
        luminaire_escaped_lm=float(sum(kc * c.escaped_lm for kc, c in zip(k, lum, strict=True))),
        luminaire_backface_lm=float(sum(kc * c.backface_lm for kc, c in zip(k, lum, strict=True))),
    )


def photometric(bands: Sequence, weights: np.ndarray = Y_WEIGHTS):
    """The photometric (CIE Y) combination Σ_c w_c X_c of three band artefacts."""
    return combine(list(bands), [float(w) for w in weights])
