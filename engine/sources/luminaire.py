"""Luminaire sources: points (isotropic, Lambertian, a photometric file's cells) and
Lambertian panels, each with its flux and its direct illuminance through a tracer.

- ``PointSource`` (delta position): E = I(ω) cos θ / d² × the transmittance along one
  shadow ray (the panes' τ at its incidence; 0 past anything opaque).
- ``AreaSource`` (a one-sided Lambertian polygon of luminance L): E = π L F, F the exact
  contour-integral form factor, times the mean transmittance of shadow rays to a 2 × 2
  grid of points on the source, a 4 × 4 grid where those differ (penumbra).

Luminaires emit light but neither block nor absorb it.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..contour import contour_form_factor
from ..rays import CHUNK_RAYS, default_threads
from ..sampling import Frames, sobol_points, uniform_sphere_directions
from ..scene import LambertianPanel, LambertianPointLuminaire, PointLuminaire, Scene

AREA_VISIBILITY_COARSE = 2  # shadow-ray targets per side of an area source
AREA_VISIBILITY_FINE = 4  # in penumbra


def visibility(tracer, origins_m: np.ndarray, targets_m: np.ndarray) -> np.ndarray:
    """Fraction [-] of light passing each segment origin → target (m,): the product of the
    glazing transmittances along it with a glazing-aware tracer, else 0 or 1.

    A glazing-aware tracer over a scene with nothing that transmits (no glazing, no holes)
    gives τ = 0 at every hit, so the first hit decides: one occlusion query per segment
    (Embree's any-hit query, several times cheaper than following closest hits), 0 for a
    zero-length segment as ``segment_transmittance`` gives.

    origins_m, targets_m : (m, 3) [m]
    """
    if hasattr(tracer, "tri_side"):
        if tracer.crossable.any():
            from ..daylight import segment_transmittance

            return segment_transmittance(tracer, origins_m, targets_m)
        seen = ~tracer.tracer.occluded(origins_m, targets_m)
        return (seen & np.any(origins_m != targets_m, axis=1)).astype(float)
    return 1.0 - tracer.occluded(origins_m, targets_m).astype(float)


def _opaque_tracer(tracer):
    """The plain RayTracer that decides visibility alone (a tracer without glazing, or a
    glazing-aware one over a scene where nothing transmits), else None."""
    if not hasattr(tracer, "tri_side"):
        return tracer
    return None if tracer.crossable.any() else tracer.tracer


def grid_visibility(tracer, origins_m: np.ndarray, targets_m: np.ndarray) -> np.ndarray:
    """``visibility`` of every origin to every target: (m, k) [-] for origins (m, 3) and
    targets (k, 3) [m] — the same segments, in the same order, as ``visibility`` of
    ``np.repeat(origins, k)`` to ``np.tile(targets, m)``.

    Where one occlusion query decides (``_opaque_tracer``), the segments are made and
    traced chunk by chunk on the tracer's threads (each chunk at most ``CHUNK_RAYS``
    segments: its arrays stay small, and numpy's work runs beside Embree's), not as one
    (m k, 3) batch."""
    m, k = len(origins_m), len(targets_m)
    rt = _opaque_tracer(tracer)
    if rt is None or m * k <= CHUNK_RAYS:
        return visibility(tracer, np.repeat(origins_m, k, axis=0), np.tile(targets_m, (m, 1))).reshape(m, k)
    out = np.empty((m, k))

    def run(a: int, b: int) -> None:
        o = np.repeat(origins_m[a:b], k, axis=0)
        t = np.tile(targets_m, (b - a, 1))
        seen = ~rt.occluded(o, t) & np.any(o != t, axis=1)
        out[a:b] = seen.reshape(b - a, k)

    rt.map_chunks(run, m, max(1, CHUNK_RAYS // k))
    return out


@njit(nogil=True, cache=True)
def _front_form_factor(points_m, normals, polygon_m, out, cut):
    """Lambert's contour sum (``engine.contour``) from receivers (m, 3) with unit normals
    (m, 3) to one convex polygon (k, 3), into out (m,) [-], for the receivers that have
    the whole polygon in front of their tangent plane. Receivers behind the polygon's
    front face, or with the polygon wholly behind their tangent plane, get 0; those whose
    tangent plane cuts the polygon get cut[i] = True and are left to
    ``contour_form_factor`` (which clips). The tests and the sum are those of
    ``contour_form_factor`` (edge by edge, in the same order), in one pass without
    temporaries; the result is not yet clipped to [0, 1]."""
    k = polygon_m.shape[0]
    ax, ay, az = (
        polygon_m[1, 0] - polygon_m[0, 0],
        polygon_m[1, 1] - polygon_m[0, 1],
        polygon_m[1, 2] - polygon_m[0, 2],
    )
    bx, by, bz = (
        polygon_m[2, 0] - polygon_m[0, 0],
        polygon_m[2, 1] - polygon_m[0, 1],
        polygon_m[2, 2] - polygon_m[0, 2],
    )
    pnx, pny, pnz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    rx = np.empty(k)
    ry = np.empty(k)
    rz = np.empty(k)
    for i in range(points_m.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        all_front = True
        any_front = False
        for v in range(k):
            rx[v] = polygon_m[v, 0] - points_m[i, 0]
            ry[v] = polygon_m[v, 1] - points_m[i, 1]
            rz[v] = polygon_m[v, 2] - points_m[i, 2]
            signed = rx[v] * nx + ry[v] * ny + rz[v] * nz
            all_front = all_front and signed >= 0
            any_front = any_front or signed > 0
        out[i] = 0.0
        cut[i] = False
        if not -(pnx * rx[0] + pny * ry[0] + pnz * rz[0]) > 0:
            continue
        if not all_front:
            cut[i] = any_front
            continue
        total = 0.0
        for v in range(k):
            w = v + 1 if v + 1 < k else 0
            cx = ry[v] * rz[w] - rz[v] * ry[w]
            cy = rz[v] * rx[w] - rx[v] * rz[w]
            cz = rx[v] * ry[w] - ry[v] * rx[w]
            cn = np.sqrt(cx * cx + cy * cy + cz * cz)
            if cn > 1e-300:
                gamma = np.arctan2(cn, rx[v] * rx[w] + ry[v] * ry[w] + rz[v] * rz[w])
                total += gamma * (cx * nx + cy * ny + cz * nz) / cn
        out[i] = -total / (2 * np.pi)


def panel_form_factor(points_m: np.ndarray, normals: np.ndarray, polygon_m: np.ndarray) -> np.ndarray:
    """Exact unoccluded form factor [-] (m,) from receivers (m, 3) with unit normals
    (m, 3) to one convex polygon (k, 3): ``contour_form_factor(points, normals,
    polygon[None])`` (front face only, clipped at the receivers' tangent planes, in
    [0, 1]), with the unclipped receivers summed by the compiled ``_front_form_factor``
    (on all cores: receivers are independent)."""
    p = np.ascontiguousarray(points_m, dtype=float)
    n = np.ascontiguousarray(normals, dtype=float)
    poly = np.ascontiguousarray(polygon_m, dtype=float)
    f = np.empty(len(p))
    cut = np.empty(len(p), dtype=np.bool_)
    bounds = np.linspace(0, len(p), default_threads() + 1).astype(int)
    with ThreadPoolExecutor(len(bounds) - 1) as pool:  # the kernel releases the GIL
        list(
            pool.map(
                lambda a, b: _front_form_factor(p[a:b], n[a:b], poly, f[a:b], cut[a:b]),
                bounds[:-1],
                bounds[1:],
            )
        )
    if cut.any():
        f[cut] = contour_form_factor(p[cut], n[cut], poly[None, :, :])
    return np.clip(f, 0.0, 1.0)


@dataclass(frozen=True)
class PointSource:
    """A source at a point; ``intensity_cd(directions (m, 3)) -> (m,)`` gives I [cd] toward
    unit directions leaving the source; flux_lm [lm]."""

    name: str
    position_m: np.ndarray
    intensity_cd: Callable[[np.ndarray], np.ndarray]
    flux_lm: float
    kind: str = "point"

    def direction_from(self, points_m: np.ndarray) -> np.ndarray:
        """Unit directions (m, 3) from receivers toward the source."""
        v = self.position_m - np.asarray(points_m, dtype=float)
        return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)

    def illuminance_lx(self, points_m, normals, tracer, offset_m: float) -> np.ndarray:
        """E = I cos θ / d² [lx] (m,) times the shadow ray's transmittance."""
        v = self.position_m - points_m
        d2 = np.einsum("ij,ij->i", v, v)
        d = np.sqrt(d2)
        w = v / np.maximum(d, 1e-300)[:, None]
        cos = np.einsum("ij,ij->i", w, normals)
        lit = (cos > 0) & (d > 0)
        e = np.zeros(len(points_m))
        if lit.any():
            e[lit] = self.intensity_cd(-w[lit]) * cos[lit] / d2[lit]
            on = np.flatnonzero(e > 0)
            e[on] *= visibility(
                tracer, points_m[on] + offset_m * normals[on], np.broadcast_to(self.position_m, (len(on), 3))
            )
        return e

    def loss_rays(self, n_rays: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rays leaving the source weighted by its intensity: origins (m, 3), directions
        (m, 3), flux per ray [lm] (m,)."""
        dirs = uniform_sphere_directions(sobol_points(n_rays, 2, seed))
        weights = self.intensity_cd(dirs) * 4 * np.pi / len(dirs)
        return np.broadcast_to(self.position_m, dirs.shape), dirs, weights


@dataclass(frozen=True)
class AreaSource:
    """A one-sided Lambertian convex polygon (front by the right-hand rule)."""

    name: str
    polygon_m: np.ndarray  # (k, 3)
    luminance_cd_m2: float
    flux_lm: float
    kind: str = "area"

    @property
    def normal(self) -> np.ndarray:
        n = np.cross(self.polygon_m[1] - self.polygon_m[0], self.polygon_m[2] - self.polygon_m[0])
        return n / np.linalg.norm(n)

    def grid_points_m(self, per_side: int) -> np.ndarray:
        """(per_side², 3) cell centres of a per_side × per_side grid over a quadrilateral."""
        a, b, _, d = self.polygon_m[:4]
        s = (np.arange(per_side) + 0.5) / per_side
        u, v = np.meshgrid(s, s)
        return a + u.reshape(-1, 1) * (b - a) + v.reshape(-1, 1) * (d - a)

    def direction_from(self, points_m: np.ndarray) -> np.ndarray:
        """Unit directions (m, 3) from receivers toward the source's centroid."""
        v = self.polygon_m.mean(axis=0) - np.asarray(points_m, dtype=float)
        return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)

    def illuminance_lx(self, points_m, normals, tracer, offset_m: float) -> np.ndarray:
        """E = π L F × visible fraction [lx] (m,) (see the module docstring)."""
        e = np.zeros(len(points_m))
        front = (points_m - self.polygon_m[0]) @ self.normal > 0  # only the front face emits
        idx = np.flatnonzero(front)
        if len(idx) == 0:
            return e
        f = panel_form_factor(points_m[idx], normals[idx], self.polygon_m)
        e[idx] = np.pi * self.luminance_cd_m2 * f
        on = idx[f > 0]
        for per_side in (AREA_VISIBILITY_COARSE, AREA_VISIBILITY_FINE):
            if len(on) == 0:
                break
            seen = grid_visibility(
                tracer, points_m[on] + offset_m * normals[on], self.grid_points_m(per_side)
            )
            fraction = seen.mean(axis=1)
            partial = seen.min(axis=1) != seen.max(axis=1)
            e[on[~partial]] *= fraction[~partial]
            if per_side == AREA_VISIBILITY_FINE:
                e[on[partial]] *= fraction[partial]
            on = on[partial]
        return e

    def loss_rays(self, n_rays: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cosine-weighted rays from points on the panel: origins, directions, flux per ray."""
        u = sobol_points(n_rays, 4, seed)
        a, b, _, d = self.polygon_m[:4]
        origins = a + u[:, :1] * (b - a) + u[:, 1:2] * (d - a)
        dirs = (
            Frames(self.normal[None, :])
            .cosine_directions(np.array([0]), u[None, :, 2], u[None, :, 3])[0]
            .astype(float)
        )
        return origins, dirs, np.full(len(dirs), self.flux_lm / len(dirs))


def isotropic(intensity_cd: float) -> Callable[[np.ndarray], np.ndarray]:
    """I(ω) = I [cd] in every direction."""
    return lambda dirs: np.full(len(dirs), float(intensity_cd))


def lambertian(peak_cd: float, aim: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """I(ω) = I₀ max(0, cos γ), γ measured from ``aim`` [cd]."""
    aim = np.asarray(aim, dtype=float)
    return lambda dirs: peak_cd * np.clip(np.asarray(dirs) @ aim, 0.0, None)


def luminaire_sources(scene: Scene, lum, photometric: Callable | None = None) -> list:
    """The light sources of one scene luminaire.

    ``photometric(scene, luminaire) -> list[PointSource]`` handles ``photometric``
    luminaires (``engine.luminaires.photometric_sources``); without it they are refused.
    """
    if isinstance(lum, PointLuminaire):
        return [
            PointSource(
                lum.name,
                np.asarray(lum.position, float),
                isotropic(lum.total_intensity_cd),
                lum.total_flux_lm,
            )
        ]
    if isinstance(lum, LambertianPointLuminaire):
        return [
            PointSource(
                lum.name,
                np.asarray(lum.position, float),
                lambertian(lum.peak_intensity_cd, np.asarray(lum.aim)),
                lum.total_flux_lm,
            )
        ]
    if isinstance(lum, LambertianPanel):
        area = lum.size_m[0] * lum.size_m[1]
        return [AreaSource(lum.name, lum.corners_m(), lum.flux_lm / (np.pi * area), lum.flux_lm)]
    if photometric is not None:
        return list(photometric(scene, lum))
    from ..errors import SceneError

    raise SceneError(("luminaires",), f"luminaire type {lum.type!r} is not supported here")
