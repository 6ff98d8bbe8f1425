"""Scene photometric luminaires → point light sources for ``engine.direct``.

``photometric_sources(scene, lum)`` is the hook ``engine.direct.light_sources`` calls for
``type: "photometric"`` luminaires. It

1. reads the distribution from ``lum.ies`` / ``lum.ldt`` / ``scene.photometric_files[lum.file]``
   (each text is parsed once per process, see ``_parse``),
2. rescales it to ``lum.flux_lm`` where given, then multiplies by ``maintenance_factor``
   (so the emitted flux is flux_lm × MF, or the file's flux × MF),
3. applies IES TILT=INCLUDE data at the luminaire's tilt (the angle between the aim and
   straight down), for every lamp-to-luminaire geometry alike,
4. places it with ``aim`` and ``spin_deg`` (``engine.photometry.frame``), and
5. splits a large luminous opening into sub-sources by the five-times rule.

The five-times rule: a luminaire may be treated as a point source at distances of at least
five times its largest luminous dimension (the inverse-square law is then within about 1 %
for a Lambertian disc; IES LM-79 / CIE 121 photometric distance). Here the opening
(length along C0, width along C90) is split into n_l × n_w equal cells with
n = ceil(5 · side / d), at most ``MAX_CELLS_PER_SIDE`` per side, where d is the
*reference distance*: the distance along the aim from the luminaire to the nearest scene
surface plane in front of it (the floor or work plane under a ceiling luminaire). Each
cell is a point source at its centre with the full distribution shape and 1/N of the
intensity; a round opening keeps the cells whose centres fall inside the ellipse. Receivers
closer than 5 × cell size to a cell (walls right next to the luminaire) are still treated
with the point law; that is the rule's stated limit.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .direct import PointSource
from .errors import PhotometryError
from .photometry import IntensityDistribution, read_ies, read_ldt
from .photometry.frame import intensity_toward_cd, luminaire_frame
from .scene import PhotometricLuminaire, Scene

MAX_CELLS_PER_SIDE = 8
FIVE_TIMES = 5.0


@lru_cache(maxsize=16)
def _parse(kind: str, text: str) -> IntensityDistribution:
    """Parse one file text (memoised: several luminaires often share one file)."""
    return read_ies(text) if kind == "ies" else read_ldt(text)


def _source_text(scene: Scene, lum: PhotometricLuminaire) -> tuple[str, str, str]:
    """(kind, text, where) of a luminaire's photometric file."""
    if lum.ies is not None:
        return "ies", lum.ies, "ies"
    if lum.ldt is not None:
        return "ldt", lum.ldt, "ldt"
    f = scene.photometric_files[lum.file]
    return (
        ("ies", f.ies, f"photometric_files.{lum.file}.ies")
        if f.ies is not None
        else ("ldt", f.ldt, f"photometric_files.{lum.file}.ldt")
    )


def tilt_deg(aim) -> float:
    """Angle between the aim and straight down [deg]."""
    a = np.asarray(aim, dtype=float)
    return float(np.degrees(np.arccos(np.clip(-a[2] / np.linalg.norm(a), -1.0, 1.0))))


def luminaire_distribution(scene: Scene, lum: PhotometricLuminaire) -> IntensityDistribution:
    """The distribution a scene luminaire emits [cd]: file, flux rescale, tilt, maintenance.

    Raises PhotometryError (naming the luminaire, the file's line and field) for a
    malformed file.
    """
    kind, text, where = _source_text(scene, lum)
    try:
        dist = _parse(kind, text)
    except PhotometryError as err:
        raise PhotometryError(
            f"luminaire {lum.name!r} ({where}): {err.args[0]}", line=err.line, field=err.field
        ) from err
    if lum.flux_lm is not None:
        dist = dist.with_flux(lum.flux_lm)
    factor = lum.maintenance_factor
    if dist.tilt is not None:
        factor *= dist.tilt.factor(tilt_deg(lum.aim))
    return dist.scaled(factor)


def reference_distance_m(scene: Scene, position, aim) -> float:
    """Distance along the aim to the nearest surface plane in front of the luminaire [m].

    Infinite where no plane lies in front. Planes only (polygon bounds ignored): a robust,
    cheap estimate of the mounting height above the floor or work plane.
    """
    p = np.asarray(position, dtype=float)
    a = np.asarray(aim, dtype=float)
    best = math.inf
    for s in scene.surfaces:
        v = np.asarray(s.vertices, dtype=float)
        n = np.cross(v[1] - v[0], v[2] - v[0])
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        denom = float(a @ n)
        if abs(denom) < 1e-9:
            continue
        t = float((v[0] - p) @ n) / denom
        if t > 1e-6:
            best = min(best, t)
    return best


def five_times_divisions(length_m: float, width_m: float, distance_m: float) -> tuple[int, int]:
    """Cells (n_l, n_w) so that each cell side ≤ distance / 5, capped per side."""

    def n(side):
        if side <= 0 or not math.isfinite(distance_m) or distance_m <= 0:
            return 1
        return int(min(MAX_CELLS_PER_SIDE, max(1, math.ceil(FIVE_TIMES * side / distance_m))))

    return n(length_m), n(width_m)


def sub_source_offsets_m(dist: IntensityDistribution, aim, spin_deg: float, distance_m: float) -> np.ndarray:
    """World offsets (k, 3) [m] of the sub-source centres from the photometric centre."""
    o = dist.opening
    n_l, n_w = five_times_divisions(o.length_m, o.width_m, distance_m)
    u = ((np.arange(n_l) + 0.5) / n_l - 0.5) * o.length_m
    v = ((np.arange(n_w) + 0.5) / n_w - 0.5) * o.width_m
    uu, vv = (x.ravel() for x in np.meshgrid(u, v, indexing="ij"))
    if o.shape == "round" and uu.size > 1:
        inside = (2 * uu / o.length_m) ** 2 + (2 * vv / o.width_m) ** 2 <= 1.0
        uu, vv = uu[inside], vv[inside]
    frame = luminaire_frame(aim, spin_deg)
    return uu[:, None] * frame[0] + vv[:, None] * frame[1]


def photometric_sources(scene: Scene, lum: PhotometricLuminaire) -> list[PointSource]:
    """Point sources [cd] for one photometric luminaire (hook for ``light_sources``).

    One source for a point or small opening, else one per five-times cell, named
    ``"<name>"`` or ``"<name>#k"``; their fluxes add up to the luminaire's flux.
    """
    dist = luminaire_distribution(scene, lum)
    aim, spin = np.asarray(lum.aim, dtype=float), float(lum.spin_deg)
    d_ref = reference_distance_m(scene, lum.position, aim)
    offsets = sub_source_offsets_m(dist, aim, spin, d_ref)
    share = dist.scaled(1.0 / len(offsets))
    flux = share.total_flux_lm()
    centre = np.asarray(lum.position, dtype=float)

    def intensity(dirs, _d=share, _a=aim, _s=spin):
        return intensity_toward_cd(_d, dirs, _a, _s)

    names = [lum.name] if len(offsets) == 1 else [f"{lum.name}#{k}" for k in range(len(offsets))]
    return [PointSource(nm, centre + off, intensity, flux) for nm, off in zip(names, offsets, strict=True)]


def luminaire_report(scene: Scene, lum: PhotometricLuminaire) -> dict:
    """Per-luminaire output: flux [lm], input power [W] and efficacy [lm/W] where known.

    The power is the file's input power (not scaled by maintenance or flux rescaling:
    a maintained luminaire draws the same power); efficacy = emitted flux / power.
    """
    dist = luminaire_distribution(scene, lum)
    flux = dist.total_flux_lm()
    power = dist.input_power_w
    lor = dist.light_output_ratio()
    return {
        "name": lum.name,
        "flux_lm": flux,
        "input_power_w": power,
        "efficacy_lm_w": flux / power if power else None,
        "light_output_ratio": lor,
        "max_intensity_cd": dist.max_intensity_cd,
    }
