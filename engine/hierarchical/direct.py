"""Direct illuminance E₀ [lx] on quadtree elements, sampled from ``engine.direct``.

An element's E₀ is the mean of E₀ at its 2 × 2 midpoint points (``elements.MIDPOINTS``,
the centres of its would-be children), each evaluated by ``engine.direct``'s public
functions (point sources: I cos θ / d² with a shadow ray; Lambertian panels: the exact
contour form factor times the fraction of shadow rays that reach the panel). The spread of
these four samples and of four more at its corners is the adaptive mesh's direct-light
oracle (see ``refine``): the corners catch a shadow edge that runs along an element's
border, between its midpoints and its neighbour's.
"""

from __future__ import annotations

import numpy as np

from ..direct import LightSource, direct_illuminance_lx, light_sources
from ..luminaires import photometric_sources
from ..rays import RayTracer
from ..scene import Scene
from .elements import CORNERS, MIDPOINTS, Forest


def scene_sources(scene: Scene) -> list[LightSource]:
    """The scene's luminaires as ``engine.direct`` light sources (photometric files too)."""
    return light_sources(scene, photometric_sources)


def direct_at_points_lx(
    sources: list[LightSource], points_m: np.ndarray, normals: np.ndarray, tracer: RayTracer, offset_m: float
) -> np.ndarray:
    """(m,) E₀ [lx] at points (m, 3) [m] with unit normals (m, 3): the sum over sources."""
    if not sources or len(points_m) == 0:
        return np.zeros(len(points_m))
    return direct_illuminance_lx(sources, points_m, normals, tracer, offset_m).sum(axis=0)


def sample_direct(
    forest: Forest, sources: list[LightSource], tracer: RayTracer, offset_m: float, at_points=None
) -> None:
    """Fill ``forest.direct_samples_lx`` and ``corner_samples_lx`` for every element that
    has none yet: E₀ of ``sources``, or ``at_points(points_m (m, 3), normals (m, 3))`` ->
    (m,) [lx] when given (daylight, ``engine.hierarchical.daylight``)."""
    todo = np.flatnonzero(np.isnan(forest.direct_samples_lx[:, 0]))
    if len(todo) == 0:
        return
    st = np.concatenate([MIDPOINTS, CORNERS])
    pts = forest.points_m(todo, st).reshape(-1, 3)
    nrm = np.repeat(forest.normal[todo], len(st), axis=0)
    e = (
        direct_at_points_lx(sources, pts, nrm, tracer, offset_m) if at_points is None else at_points(pts, nrm)
    ).reshape(len(todo), len(st))
    forest.direct_samples_lx[todo] = e[:, :4]
    forest.corner_samples_lx[todo] = e[:, 4:]


def element_direct_lx(forest: Forest) -> np.ndarray:
    """(e,) E₀ [lx] of every element: the mean of its four samples."""
    return forest.direct_samples_lx.mean(axis=1)
