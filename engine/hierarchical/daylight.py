"""Daylight on the adaptive mesh: the sky, its ground and the sun at arbitrary points,
without Monte Carlo noise (docs/methods.md, "The adaptive mesh in daylight").

The direct-light oracle (``method.refine_by_direct_light``) compares eight E₀ samples of
every element; noise in them would read as variation and refine everywhere. So E₀ at a
point is taken by the uniform pipeline's own functions (``engine.daylight``) in their
deterministic forms:

- **through openings** (path a): ``through_openings_lx(midpoints=True)``: the exact
  contour form factor of every opening cell, times the kernel-weighted τ·L over a fixed
  ``CELL_POINTS`` × ``CELL_POINTS`` midpoint grid on each convex piece of the cell, the
  same cell points for every receiver (glazing τ by its angle model at each ray's
  incidence, as in the uniform run);
- **open sky** (path b): ``open_sky_lx(shared=True)``: ``OPEN_SKY_RAYS`` cosine-weighted
  Sobol' directions, the same in every receiver's frame (zero inside a closed room);
- **sun**: ``sun_lx``, one shadow ray along the sun per point (a sharp sun-patch edge, as
  it is).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..daylight import DaylightDirect, DaylightScene, open_sky_lx, sun_lx, through_openings_lx
from ..sky import SkyDistribution

CELL_POINTS = 3
"""Midpoints per side of each convex piece of an opening cell (``through_openings_lx``) for
the elements' E₀ (cells of the root patch size)."""
SENSOR_CELL_POINTS = 3
"""The same at sensors (cells of ``engine.daylight.OPENING_CELL_MIN_M``)."""
OPEN_SKY_RAYS = 256
"""Open-sky directions per point (``open_sky_lx``), shared by every point."""


def daylight_at_points(
    ds: DaylightScene,
    sky: SkyDistribution,
    points_m: np.ndarray,
    normals: np.ndarray,
    seed: int,
    cell_points: int = CELL_POINTS,
    open_rays: int = OPEN_SKY_RAYS,
) -> DaylightDirect:
    """Direct daylight at points (m, 3) [m] facing unit normals (m, 3), split by path and
    source (``DaylightDirect``, each (m,)), deterministic (module doc): a point's value
    does not depend on which other points are asked with it."""
    pts = np.asarray(points_m, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    a_sky, a_ground = through_openings_lx(ds, sky, pts, nrm, seed, per_side=cell_points, midpoints=True)
    b_sky, b_ground, noise = open_sky_lx(ds, sky, pts, nrm, open_rays, seed, shared=True)
    sun, sun_via = sun_lx(ds, sky, pts, nrm)
    return DaylightDirect(
        a_sky,
        b_sky,
        a_ground,
        b_ground,
        sun,
        sun_via,
        noise,
        sky.sky_ground_luminance_cd_m2,
        sky.sun_ground_luminance_cd_m2,
    )


@dataclass(frozen=True)
class DaylightE0:
    """E₀ [lx] at points from the sky (with its ground), the sun (with its ground) and the
    luminaires: the callable ``hierarchical_radiosity(direct_at_points=)`` samples the
    elements with.

    ds : the glazing-aware tracer; sky : the prepared sky (None: luminaires only);
    luminaires : ``engine.direct`` light sources, traced on ``tracer`` (the room's patches:
    glazing is opaque to them, as to the links); seed : of the open-sky directions
    """

    ds: DaylightScene
    sky: SkyDistribution | None
    luminaires: list
    tracer: object
    offset_m: float
    seed: int

    def parts(self, points_m: np.ndarray, normals: np.ndarray) -> DaylightDirect | None:
        """Daylight at the points (``daylight_at_points``), None without a sky."""
        if self.sky is None or len(points_m) == 0:
            return None
        return daylight_at_points(self.ds, self.sky, points_m, normals, self.seed)

    def __call__(self, points_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(m,) E₀ [lx] of every source at points (m, 3) [m] facing normals (m, 3)."""
        from .direct import direct_at_points_lx

        e = direct_at_points_lx(self.luminaires, points_m, normals, self.tracer, self.offset_m)
        day = self.parts(points_m, normals)
        return e if day is None else e + day.sky_part_lx + day.sun_part_lx
