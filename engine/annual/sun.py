"""The sun at its true position every hour (docs/annual.md, "The sun").

Two parts, per window group:

- **Direct sun** at every sensor for every hour, exact: E = E_dn cos θ τ along one shadow
  ray toward that hour's sun (mid-hour, ``engine.annual.weather.sun_positions``), with τ
  the product of the panes' transmittances at the ray's incidence, 0 past anything
  opaque (``engine.daylight.trace_transmission``: glazing both ways, holes,
  obstructions), as point-in-time daylight does (``engine.daylight.sun_lx``). All
  (hour, sensor) rays are traced in batches; the sun is never spread over sky patches.
- **Interreflected sun** from *representative suns*: the nodes of a lattice in the sun's
  equatorial coordinates (declination δ, hour angle ω) at ``spacing_deg``, only the
  corners of the cells the year's hours fall in (an hour whose cell straddles an
  opening's plane is its own node). For each node the sun's light on the patches is
  traced light-first from points on the openings (``sun_through_openings``: each point's
  flux through the opening goes in along the sun's direction to the first patch it
  meets), split by the window group of the opening it entered through; patches that see
  the sky directly integrate their own sunlit fraction by shadow rays
  (``patch_sun_per_unit``, the earlier method for every patch, ``method="patches"``).
  Every node's E₀ is a right-hand side of the same radiosity system, and the
  interreflected illuminance at the sensors per unit E_dn is gathered with the sensors'
  final-gather weights. An hour's interreflected sun is the bilinear interpolation (in
  δ, ω) of its cell's four nodes, times that hour's E_dn.

The per-node sensor values depend on geometry, materials, the site's latitude and the
scene's north only, and are cached on disk by that key (nodes added as new hours need
them).

Window groups: the leading axis k runs over the given group
names, then ``""`` for every opening in no group. Direct sun belongs to the group of the
first opening its shadow ray crosses against the opening's front normal (the room's own
window); sun reaching a point without crossing an opening (an exterior surface) to ``""``.
Interreflected sun belongs to the group through which the sun reached the patch that
first reflected it.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ..cache import GeometryCache
from ..daylight import (
    MAX_CROSSINGS,
    DaylightScene,
    _cell_ray_origins,
    _cell_transmittance,
    first_hit,
    trace_transmission,
)
from ..formfactors import PatchSampler
from ..patches import PatchSet
from ..scene import Scene
from ..sensors import stacked_sensors
from ..sun import north_east_vectors
from .coefficients import (
    DENSE_LU_MAX_PATCHES,
    adjoint_gather,
    dense_factorisation,
    group_names,
    opening_group_of_cells,
    solve_columns,
)
from .weather import HourlySun

Progress = Callable[[str, float], None]

DEFAULT_SUN_SPACING_DEG = 2.0
"""Lattice step of the representative suns in declination and hour angle [deg]: no hour's
sun is farther than spacing/√2 from a node (docs/annual.md, "The sun": the error measured)."""

SUN_FINE_POINTS = 233
"""Shadow rays on a patch where the detection grid's disagree: a Fibonacci lattice of
this many points (``fibonacci_lattice``). Its points have distinct coordinates along both
patch axes, so the sunlit fraction behind a shadow edge parallel to a patch side moves in
steps of 1/233 of the patch as the sun moves, where a 16 × 16 midpoint grid jumps by a
whole row (1/16) at once: the interreflected sun stays a near-continuous function of the
sun's direction, which the interpolation between representative suns needs."""

SUN_DETECT_POINTS = 4
SUN_DETECT_INSET = 0.01
"""The first shadow rays on each patch: a closed 4 × 4 grid from 1 % to 99 % of each side
(``detection_grid``), the fine lattice where they disagree. A straight shadow edge
crossing a convex patch leaves a corner on each side, so it flips a corner ray unless it
passes within the 1 % inset; a shadow strip (a mullion's, or the thin sun strip of a sun
grazing a window) or a sun-spot corner narrower than a third of the patch can fall
between the rays."""

SUN_METHOD = "openings"
"""How the interreflected sun's light on the patches is found: "openings" (traced
light-first from points on the openings, ``sun_through_openings``) or "patches" (each
patch's own shadow rays, ``patch_sun_per_unit``: the earlier method, kept as a reference)."""

RAYS_PER_BATCH = 1 << 20
"""Shadow rays traced per batch (bounds memory) [-]."""


@dataclass(frozen=True, eq=False)
class SunLight:
    """The sun of every computed hour at every sensor, per window group.

    groups: window-group names, then "" (every opening in no group)
    hours: (h,) int record indices into the weather year that were computed
    direct_lx: (k, h, n) float32 direct sunlight at the sensors through each group, all
        shades open, sun at its true position that hour [lx] (ASE, LM-83)
    total_lx: (k, h, n) float32 direct + interreflected sunlight [lx] (no sky, and not the
        sun's light reflected by the ground outside: that is in the ground column of the
        sky coefficients)
    sensor_names: scene.sensors names in order; sensor_slices: name -> its columns of n
    spacing_deg: lattice step of the representative suns [deg] (None: every hour its own)
    representative_suns: number of representative suns the interreflection was solved for
    key: cache key of the per-representative-sun solve
    """

    groups: tuple[str, ...]
    hours: np.ndarray
    direct_lx: np.ndarray
    total_lx: np.ndarray
    sensor_names: tuple[str, ...] = ()
    sensor_slices: dict = field(default_factory=dict)
    spacing_deg: float | None = DEFAULT_SUN_SPACING_DEG
    representative_suns: int = 0
    key: str = ""

    @property
    def interreflected_lx(self) -> np.ndarray:
        """(k, h, n) the interreflected part alone [lx]."""
        return self.total_lx - self.direct_lx


# --------------------------------------------------------------------- window groups


def opening_group_index(ds: DaylightScene, window_groups: Mapping[str, Sequence[str]] | None) -> np.ndarray:
    """(o,) the group index of each opening of ``ds``: that of its cells
    (``coefficients.opening_group_of_cells``, which checks the groups), the last ("") for
    an opening in no group."""
    cell_group = opening_group_of_cells(ds, window_groups)
    out = np.full(len(ds.opening_name), len(group_names(window_groups)) - 1, dtype=np.int64)
    out[ds.cell_opening] = cell_group
    return out


def _group_of_rays(first: np.ndarray, opening_group: np.ndarray, k: int) -> np.ndarray:
    """Group (m,) of rays whose first opening crossed is ``first`` (m,) (-1: none -> "")."""
    return (
        np.where(first >= 0, opening_group[np.maximum(first, 0)], k - 1)
        if len(opening_group)
        else np.full(len(first), k - 1)
    )


# ----------------------------------------------------------------- sun coordinates


def _equatorial_frame(latitude_deg: float, north_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World unit vectors: the celestial pole P, the equator's meridian point M (above the
    horizon) and west W, at a site of latitude φ [deg] in a scene turned by north_deg."""
    north, east = north_east_vectors(north_deg)
    up = np.array([0.0, 0.0, 1.0])
    phi = np.radians(latitude_deg)
    pole = np.cos(phi) * north + np.sin(phi) * up
    meridian = -np.sin(phi) * north + np.cos(phi) * up
    return pole, meridian, -east


def equatorial_from_directions(
    directions: np.ndarray, latitude_deg: float, north_deg: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Declination δ and hour angle ω (west positive, in (−180, 180]) [deg] (m,) of world
    unit directions (m, 3) toward the sun: d = cos δ cos ω M + cos δ sin ω W + sin δ P.
    At noon (ω = 0) the altitude is 90° − |φ − δ|."""
    pole, meridian, west = _equatorial_frame(latitude_deg, north_deg)
    d = np.asarray(directions, dtype=float)
    dec = np.degrees(np.arcsin(np.clip(d @ pole, -1.0, 1.0)))
    ha = np.degrees(np.arctan2(d @ west, d @ meridian))
    return dec, ha


def directions_from_equatorial(
    declination_deg: np.ndarray, hour_angle_deg: np.ndarray, latitude_deg: float, north_deg: float = 0.0
) -> np.ndarray:
    """Inverse of ``equatorial_from_directions``: (m, 3) world unit vectors."""
    pole, meridian, west = _equatorial_frame(latitude_deg, north_deg)
    dec = np.radians(np.asarray(declination_deg, dtype=float))[:, None]
    ha = np.radians(np.asarray(hour_angle_deg, dtype=float))[:, None]
    return np.cos(dec) * (np.cos(ha) * meridian + np.sin(ha) * west) + np.sin(dec) * pole


@dataclass(frozen=True)
class RepresentativeSuns:
    """Representative sun directions and each hour's interpolation weights.

    directions: (r, 3) world unit vectors; nodes: (r, 3) int keys (``representative_suns``;
    None when every hour is its own node); weights: (h, r) CSR, bilinear in (δ, ω) on
    four nodes (one for an hour that is its own node), each row summing to 1;
    spacing_deg: Δ [deg]
    """

    directions: np.ndarray
    nodes: np.ndarray | None
    weights: sp.csr_matrix
    spacing_deg: float | None


def _hour_angle_step_deg(spacing_deg: float) -> float:
    """Δω [deg]: the largest step ≤ spacing_deg that divides 360° (the lattice wraps)."""
    return 360.0 / np.ceil(360.0 / spacing_deg)


EXACT_NODE_UNIT_DEG = 1e-6
"""Resolution of an hour's own node's (δ, ω) key [deg]."""


def representative_suns(
    directions: np.ndarray,
    latitude_deg: float,
    north_deg: float = 0.0,
    spacing_deg: float | None = None,
    planes: np.ndarray | None = None,
) -> RepresentativeSuns:
    """The lattice nodes at the corners of the cells holding each hour's sun (h, 3), and
    the bilinear weights in (δ, ω) of each hour on its cell's four corners.

    planes: (o, 3) unit normals of the openings: an hour whose sun lies on another side of
    an opening's plane than one of its cell's corners, or within one lattice step of the
    plane (the sun grazing a façade, where the light let in has a kink: zero behind,
    growing with the cosine in front, fast relative to itself), is its own node instead, as with spacing_deg None (every hour its own node: no
    interpolation, the exact answer, at one patch-sun integration per hour).

    nodes (r, 3) int: (0, i, j) for δ = i Δ, ω = j Δω; (1, δ, ω) in units of
    EXACT_NODE_UNIT_DEG for an hour's own node.
    """
    d = np.asarray(directions, dtype=float)
    h = len(d)
    if spacing_deg is None:
        return RepresentativeSuns(d.copy(), None, sp.identity(h, format="csr"), None)
    if not spacing_deg > 0:
        raise ValueError(f"spacing_deg must be > 0, got {spacing_deg}")
    step_ha = _hour_angle_step_deg(spacing_deg)
    n_ha = round(360.0 / step_ha)
    dec, ha = equatorial_from_directions(d, latitude_deg, north_deg)
    x, y = dec / spacing_deg, ha / step_ha
    i0, j0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    t, u = x - i0, y - j0
    corner_i = np.stack([i0, i0 + 1, i0, i0 + 1], axis=1)
    corner_j = np.stack([j0, j0, j0 + 1, j0 + 1], axis=1) % n_ha
    w = np.stack([(1 - t) * (1 - u), t * (1 - u), (1 - t) * u, t * u], axis=1)
    keys = np.stack([np.zeros_like(corner_i), corner_i, corner_j], axis=-1)  # (h, 4, 3)
    if planes is not None and len(planes):
        corner_dirs = node_directions(keys.reshape(-1, 3), latitude_deg, north_deg, spacing_deg).reshape(
            h, 4, 3
        )
        cos_h = d @ np.asarray(planes).T  # (h, o)
        cos_c = corner_dirs @ np.asarray(planes).T  # (h, 4, o)
        straddle = np.any((cos_c > 0) != (cos_h > 0)[:, None, :], axis=(1, 2))
        near = np.abs(cos_h).min(axis=1) < np.sin(np.radians(spacing_deg))
        own = straddle | near
        unit = EXACT_NODE_UNIT_DEG
        keys[own] = np.stack(
            [np.ones(own.sum()), np.round(dec[own] / unit), np.round(ha[own] / unit)], axis=-1
        )[:, None, :].astype(np.int64)
        w[own] = [1.0, 0.0, 0.0, 0.0]
    nodes, inverse = np.unique(keys.reshape(-1, 3), axis=0, return_inverse=True)
    weights = sp.csr_matrix((w.ravel(), (np.repeat(np.arange(h), 4), inverse.ravel())), shape=(h, len(nodes)))
    weights.eliminate_zeros()
    node_dirs = node_directions(nodes, latitude_deg, north_deg, spacing_deg)
    return RepresentativeSuns(node_dirs, nodes, weights, float(spacing_deg))


def node_directions(
    nodes: np.ndarray, latitude_deg: float, north_deg: float, spacing_deg: float
) -> np.ndarray:
    """(r, 3) world unit vectors of nodes (r, 3): (0, i, j) lattice nodes δ = i Δ,
    ω = j Δω; (1, δ, ω) an hour's own node in units of EXACT_NODE_UNIT_DEG."""
    step_ha = _hour_angle_step_deg(spacing_deg)
    own = nodes[:, 0] == 1
    dec = np.where(own, nodes[:, 1] * EXACT_NODE_UNIT_DEG, nodes[:, 1] * spacing_deg)
    ha = np.where(own, nodes[:, 2] * EXACT_NODE_UNIT_DEG, nodes[:, 2] * step_ha)
    return directions_from_equatorial(dec, ha, latitude_deg, north_deg)


# ----------------------------------------------------------------------- direct sun


def direct_sun_lx(
    ds: DaylightScene,
    directions: np.ndarray,
    direct_normal_lx: np.ndarray,
    points_m: np.ndarray,
    normals: np.ndarray,
    opening_group: np.ndarray,
    k: int,
    rays_per_batch: int = RAYS_PER_BATCH,
) -> np.ndarray:
    """Direct sun [lx] (k, h, n) float32 at points (n, 3) with unit normals (n, 3) for suns
    (h, 3) of normal illuminance (h,) [lx]: E_dn cos θ τ along one shadow ray per
    (hour, point), split by the group of the first opening crossed (``opening_group_index``).
    """
    h, n = len(directions), len(points_m)
    out = np.zeros((k, h, n), dtype=np.float32)
    if h == 0 or n == 0:
        return out
    cos = np.asarray(directions) @ np.asarray(normals).T  # (h, n)
    lit_h, lit_n = np.nonzero((cos > 0) & (np.asarray(direct_normal_lx)[:, None] > 0))
    origins = np.asarray(points_m) + ds.offset_m * np.asarray(normals)
    for a in range(0, len(lit_h), rays_per_batch):
        hh, nn = lit_h[a : a + rays_per_batch], lit_n[a : a + rays_per_batch]
        tau, first = _shadow_rays(ds, origins[nn], np.asarray(directions)[hh])
        g = _group_of_rays(first, opening_group, k)
        out[g, hh, nn] = direct_normal_lx[hh] * cos[hh, nn] * tau
    return out


def _shadow_rays(ds: DaylightScene, origins_m: np.ndarray, directions: np.ndarray):
    """``trace_transmission`` (τ (m,), first opening crossed (m,)) of rays (m, 3),
    (m, 3), the same numbers: a first triangle-only pass, and the full trace only for the
    rays whose first hit is glazing or a hole or nothing (a ray whose first hit is opaque
    has τ = 0 and has crossed no opening)."""
    m = len(origins_m)
    tau = np.zeros(m)
    first = np.full(m, -1, dtype=np.int64)
    tri = first_hit(ds, origins_m, directions)
    go = np.flatnonzero((tri < 0) | ds.crossable[np.maximum(tri, 0)])
    if len(go):
        tau[go], first[go] = trace_transmission(ds, np.asarray(origins_m)[go], np.asarray(directions)[go])
    return tau, first


# --------------------------------------------------------------- sun on the patches


def _grid_points(sampler: PatchSampler, uv: np.ndarray, patch: np.ndarray) -> np.ndarray:
    """Points (m, q, 3) [m] on patches (m,) at the parameters uv (q, 2) in [0, 1]²; the
    triangle of a non-parallelogram patch picked as ``engine.daylight.patch_sun_lx`` does."""
    u1, u2 = uv[:, 0], uv[:, 1]
    q = len(u1)
    u0 = (np.arange(q) * 0.6180339887498949 + 0.5) % 1.0
    m = len(patch)
    return sampler.points(patch, np.tile(u0, (m, 1)), np.tile(u1, (m, 1)), np.tile(u2, (m, 1))).astype(float)


def detection_grid(points: int = SUN_DETECT_POINTS, inset: float = SUN_DETECT_INSET) -> np.ndarray:
    """(points², 2) parameters of a closed square grid from ``inset`` to 1 − ``inset``: it
    reaches the patch's edges, so a shadow edge crossing the patch flips at least one of
    its points (a midpoint grid misses an edge in its outer half-cell)."""
    g = inset + (1.0 - 2.0 * inset) * np.arange(points) / (points - 1)
    return np.stack([x.ravel() for x in np.meshgrid(g, g)], axis=1)


def fibonacci_lattice(n: int) -> np.ndarray:
    """(n, 2) points ((i + ½)/n, frac((i g + ½)/n)) of a rank-1 lattice with generator g
    the integer nearest n/φ that is coprime with n (for Fibonacci n, the previous
    Fibonacci number: the Fibonacci lattice). Both coordinates are permutations of
    (i + ½)/n."""
    g = round(n / ((1 + 5**0.5) / 2))
    while np.gcd(g, n) != 1:
        g += 1
    i = np.arange(n)
    return np.stack([(i + 0.5) / n, ((i * g) % n + 0.5) / n], axis=1)


def _trace_pairs(ds, origins, directions, pair_sun, opening_group, k):
    """τ (p, q) and group (p, q) of shadow rays from origins (p, q, 3) toward each pair's sun."""
    p, q, _ = origins.shape
    tau, first = _shadow_rays(ds, origins.reshape(-1, 3), np.repeat(directions[pair_sun], q, axis=0))
    return tau.reshape(p, q), _group_of_rays(first, opening_group, k).reshape(p, q)


def _fractions(tau: np.ndarray, g: np.ndarray, k: int) -> np.ndarray:
    """Mean τ per pair split by group: (k, p) from τ and group (p, q)."""
    p, q = tau.shape
    pair = np.repeat(np.arange(p), q)
    return np.bincount(g.ravel() * p + pair, weights=tau.ravel() / q, minlength=k * p).reshape(k, p)


def patch_radius_m(patches: PatchSet) -> np.ndarray:
    """(n,) distance from each patch's centroid to its farthest vertex [m]."""
    tri = patches.patch_triangles
    owner = np.repeat(np.arange(patches.n_patches), np.diff(patches.patch_triangle_ptr))
    corner = patches.vertices_m[patches.triangles[tri]]  # (m, 3, 3)
    far = np.linalg.norm(corner - patches.centroid_m[owner][:, None, :], axis=2).max(axis=1)
    out = np.zeros(patches.n_patches)
    np.maximum.at(out, owner, far)
    return out


def _opening_rectangles(ds: DaylightScene):
    """Per planar opening (each cell on its own where an opening is not planar): unit
    normal ν (3,), in-plane axes (2, 3), a point of the plane (3,) and the bounding
    rectangle of its cells' polygons in those axes (2, 2) [m] (low, high per axis)."""
    out = []
    for o in np.unique(ds.cell_opening):
        cells = np.flatnonzero(ds.cell_opening == o)
        nu = ds.cell_normal[cells[0]]
        planar = np.all(np.abs(ds.cell_normal[cells] - nu) < 1e-9) and np.all(
            np.abs((ds.cell_centroid_m[cells] - ds.cell_centroid_m[cells[0]]) @ nu) < 1e-9
        )
        for group in [cells] if planar else [[c] for c in cells]:
            nu = ds.cell_normal[group[0]]
            u = np.cross(nu, [1.0, 0.0, 0.0] if abs(nu[0]) < 0.9 else [0.0, 1.0, 0.0])
            axes = np.stack([u / np.linalg.norm(u), np.cross(nu, u / np.linalg.norm(u))])
            origin = ds.cell_centroid_m[group[0]]
            vert = ds.cell_polygons_m[np.isin(ds.cell_of_polygon, group)].reshape(-1, 3)
            uv = (vert - origin) @ axes.T
            out.append((nu, axes, origin, np.stack([uv.min(axis=0), uv.max(axis=0)])))
    return out


def may_pass_an_opening(
    ds: DaylightScene, centres_m: np.ndarray, radius_m: np.ndarray, directions: np.ndarray
) -> np.ndarray:
    """(r, n) bool: False only where no ray from any point within radius_m (n,) [m] of
    centres_m (n, 3) toward the sun (r, 3) can cross an opening.

    Conservative bound per planar opening (unit normal ν, a point c of its plane, the
    bounding rectangle of its cells in in-plane axes): the ray from the centre x₀ meets
    the plane at t₀ = ν·(c − x₀)/(ν·d); a ray from x₀ + e (|e| ≤ R) meets it at
    t₀ − ν·e/(ν·d), at most m = R (1 + 1/|ν·d|) from the centre ray's point, so it can
    cross the opening only if t₀ + R/|ν·d| > 0 and the centre ray's point lies within
    the rectangle grown by m on every side. A sun within 1e-6 of the plane passes.
    """
    d = np.asarray(directions, dtype=float)
    r, n = len(d), len(centres_m)
    out = np.zeros((r, n), dtype=bool)
    if ds.n_cells == 0 or r == 0 or n == 0:
        return out
    for nu, axes, c, box in _opening_rectangles(ds):
        nd = d @ nu  # (r,)
        grazing = np.abs(nd) < 1e-6
        inv = 1.0 / np.where(grazing, 1.0, np.abs(nd))
        t0 = ((c - centres_m) @ nu)[None, :] / np.where(grazing, 1.0, nd)[:, None]  # (r, n)
        margin = radius_m[None, :] * inv[:, None]
        grow = radius_m[None, :] + margin
        inside = (t0 + margin > 0) | grazing[:, None]
        for axis in range(2):
            # in-plane coordinate of x₀ + t₀ d − c along this axis
            w = ((centres_m - c) @ axes[axis])[None, :] + t0 * (d @ axes[axis])[:, None]
            inside &= (w >= box[0, axis] - grow) & (w <= box[1, axis] + grow)
        out |= inside | grazing[:, None]
    return out


SKY_TEST_POINTS = 2
SKY_TEST_DIRECTIONS = 32
"""Rays of ``sees_sky_directly``: from a closed SKY_TEST_POINTS² grid on each patch
(``detection_grid``), SKY_TEST_DIRECTIONS directions per point, a Fibonacci lattice over
the hemisphere turned about the normal by a different angle at each point, so that a
patch's 128 rays go in 128 distinct directions (about 0.05 sr each)."""


def sees_sky_directly(
    ds: DaylightScene,
    patches: PatchSet,
    directions: int = SKY_TEST_DIRECTIONS,
    points: int = SKY_TEST_POINTS,
) -> np.ndarray:
    """(n,) bool: the patches that one of their ``detection_grid(points)`` points sees the
    sky from along one of its ``directions`` hemisphere rays: the ray's first hit is
    nothing at all (exterior and site patches). A ray whose first hit is glazing or a hole
    crosses an opening, which the light through the openings accounts for. A patch seeing
    the sky only through a gap narrower than the rays' spacing is missed."""
    sampler = PatchSampler(patches)
    n = patches.n_patches
    probe = (
        _grid_points(sampler, detection_grid(points), np.arange(n)) + ds.offset_m * patches.normal[:, None, :]
    )
    q = probe.shape[1]
    uv = fibonacci_lattice(directions)
    turn = (np.arange(q) * 0.6180339887498949)[:, None]  # (q, 1) per point, in turns
    z, phi = uv[None, :, 0], 2 * np.pi * (uv[None, :, 1] + turn)  # (q, m)
    local = np.stack(
        [np.sqrt(1 - z**2) * np.cos(phi), np.sqrt(1 - z**2) * np.sin(phi), np.broadcast_to(z, phi.shape)],
        axis=-1,
    )  # (q, m, 3)
    nrm = patches.normal
    helper_axis = np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(nrm, helper_axis)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(nrm, t1)
    m = directions
    out = np.zeros(n, dtype=bool)
    step = max(1, RAYS_PER_BATCH // (q * m))
    for a in range(0, n, step):
        j = np.arange(a, min(n, a + step))
        world = (
            local[None, ..., 0:1] * t1[j][:, None, None]
            + local[None, ..., 1:2] * t2[j][:, None, None]
            + local[None, ..., 2:3] * nrm[j][:, None, None]
        )  # (patch, point, direction, 3)
        origins = np.broadcast_to(probe[j][:, :, None, :], world.shape).reshape(-1, 3)
        tri = first_hit(ds, origins, world.reshape(-1, 3))
        out[j] = (tri < 0).reshape(len(j), -1).any(axis=1)
    return out


def patch_sun_per_unit(
    ds: DaylightScene,
    patches: PatchSet,
    directions: np.ndarray,
    opening_group: np.ndarray,
    k: int,
    fine: int = SUN_FINE_POINTS,
    rays_per_batch: int = RAYS_PER_BATCH,
    sky_seen: np.ndarray | None = None,
    only: np.ndarray | None = None,
) -> np.ndarray:
    """Direct sun on each patch per unit direct-normal illuminance [lx/lx] (k, r, n) for
    suns (r, 3): cos θ × the sunlit fraction, split by the group of the opening the sun
    came through.

    Each facing (sun, patch) pair is first probed on the closed ``detection_grid``
    (SUN_DETECT_POINTS² shadow rays reaching the patch's edges); where they all agree the
    fraction is their common τ, else it is the mean over a ``fine``-point Fibonacci
    lattice (``engine.daylight.patch_sun_lx`` refines on a 32 × 32 midpoint grid): for a
    straight shadow edge parallel to a patch side its error is at most 1/fine of the
    patch's sun, and for any edge O(log fine / fine).

    sky_seen: (n,) bool, the patches that may see the sky other than through an opening
    (``sees_sky_directly``); the others are traced only for the suns
    ``may_pass_an_opening`` lets through (none given: every facing pair is traced).
    only: (n,) bool, the patches to compute (the others are 0; default all).
    """
    r, n = len(directions), patches.n_patches
    out = np.zeros((k, r, n))
    sampler = PatchSampler(patches)
    probe = _grid_points(sampler, detection_grid(), np.arange(n)) + ds.offset_m * patches.normal[:, None, :]
    uv_fine = fibonacci_lattice(fine)
    cos = np.asarray(directions) @ patches.normal.T  # (r, n)
    lit = cos > 0
    if only is not None:
        lit &= np.asarray(only, dtype=bool)[None, :]
    if sky_seen is not None:
        # sun reaches a patch that sees no sky directly only through an opening
        radius = patch_radius_m(patches) + ds.offset_m
        lit[:, ~sky_seen] &= may_pass_an_opening(
            ds, patches.centroid_m[~sky_seen], radius[~sky_seen], directions
        )
    pair_sun, pair_patch = np.nonzero(lit)
    step = max(1, rays_per_batch // probe.shape[1])
    fine_step = max(1, rays_per_batch // fine)
    for a in range(0, len(pair_sun), step):
        s, j = pair_sun[a : a + step], pair_patch[a : a + step]
        tau, g = _trace_pairs(ds, probe[j], directions, s, opening_group, k)
        frac = _fractions(tau, g, k)
        mixed = (tau.min(axis=1) != tau.max(axis=1)) | (g.min(axis=1) != g.max(axis=1))
        todo = np.flatnonzero(mixed)
        for b in range(0, len(todo), fine_step):
            t = todo[b : b + fine_step]
            pts = _grid_points(sampler, uv_fine, j[t]) + ds.offset_m * patches.normal[j[t]][:, None, :]
            frac[:, t] = _fractions(*_trace_pairs(ds, pts, directions, s[t], opening_group, k), k)
        out[:, s, j] = frac * cos[s, j]
    return out


# ------------------------------------------------------ sun through the openings


OPENING_SAMPLES = 13
"""Sun rays per opening cell of the light-first sun (``opening_samples``): a Fibonacci
lattice of this many points, shifted by a seeded random vector per cell. Measured on the
sidelit office (0.25 m cells, 100 Chicago hours, every hour its own sun, against 377 rays
per cell; docs/annual.md, "The sun"): at the sensors 2.3 % at worst and 0.22 % rms with 13
rays, 5.8 % and 0.36 % with 8; with the 2° lattice's interpolation 4.9 % / 0.43 % with
13 and 4.6 % / 0.41 % with 21, the lattice dominating."""


OPENING_FINE_SAMPLES = 89
"""Sun rays on an opening cell that an obstruction's shadow edge crosses for a sun (its
``OPENING_SAMPLES`` paths toward the sun disagree, or a neighbouring cell's agree on
another value: ``_edge_cells``): a shifted Fibonacci lattice of this many points carries
the cell's light instead (``sun_through_openings``' ``fine``). Measured on the site
office's overhang (tests/engine/annual/test_sun_openings.py): the shadow's flux within
0.04-0.24 % of plane geometry."""


@dataclass(frozen=True)
class OpeningSamples:
    """Points on the openings that the sun is traced from, the same for every sun.

    points_m: (q, 3) on the cells [m]; cell: (q,) the cell of each; area_m2: (q,) the
    area each point stands for (a cell's area over its points) [m²]; normal: (q, 3) its
    cell's unit normal (into the room: the side its light enters); per_cell: points per
    cell (cell c's are rows c·per_cell … (c + 1)·per_cell − 1)
    """

    points_m: np.ndarray
    cell: np.ndarray
    area_m2: np.ndarray
    normal: np.ndarray
    per_cell: int = OPENING_SAMPLES


def opening_samples(ds: DaylightScene, per_cell: int = OPENING_SAMPLES, seed: int = 0) -> OpeningSamples:
    """``per_cell`` points on every opening cell of ``ds``: a rank-1 (Fibonacci) lattice in
    the unit square, shifted modulo 1 by a random vector per cell (seeded: a
    Cranley–Patterson rotation, so each point is uniform over its cell and neighbouring
    cells' patterns do not line up), mapped onto the cell's convex pieces by area
    (``engine.daylight._cell_ray_origins``, as the opening inflow does). Each point stands
    for area / per_cell of its cell, so the points' areas sum to the openings' exactly."""
    c = ds.n_cells
    if c == 0 or per_cell < 1:
        return OpeningSamples(
            np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), per_cell
        )
    rng = np.random.default_rng(seed)
    lattice = fibonacci_lattice(per_cell)  # (q, 2)
    uv = (lattice[None] + rng.random((c, 1, 2))) % 1.0  # (c, q, 2)
    piece = (np.arange(per_cell)[None, :] / per_cell + rng.random((c, 1))) % 1.0
    pts = _cell_ray_origins(ds, piece, uv[..., 0], uv[..., 1]).reshape(-1, 3)
    cell = np.repeat(np.arange(c), per_cell)
    return OpeningSamples(pts, cell, ds.cell_area_m2[cell] / per_cell, ds.cell_normal[cell], per_cell)


def open_outside(ds: DaylightScene, patches: PatchSet) -> np.ndarray:
    """(cells,) bool: nothing of the scene lies beyond the cell's plane on its outer side
    (every vertex at most half a ray offset outside it), so a ray leaving the cell toward
    a sun on that side meets nothing and arrives with τ = 1: those rays are not traced.
    Hole triangles lie inside their surfaces, whose vertices are the patches'."""
    out = np.zeros(ds.n_cells, dtype=bool)
    v = patches.vertices_m
    for nu, _, c, _ in _opening_rectangles(ds):
        beyond = ((v - c) @ nu).min() < -0.5 * ds.offset_m
        cells = np.flatnonzero(
            (np.abs(ds.cell_normal @ nu - 1.0) < 1e-9) & (np.abs((ds.cell_centroid_m - c) @ nu) < 1e-9)
        )
        out[cells] = not beyond
    return out


def sun_through_openings(
    ds: DaylightScene,
    patches: PatchSet,
    samples: OpeningSamples,
    directions: np.ndarray,
    cell_group: np.ndarray,
    k: int,
    receive: np.ndarray | None = None,
    outside_open: np.ndarray | None = None,
    fine: OpeningSamples | None = None,
    rays_per_batch: int = RAYS_PER_BATCH,
) -> list[sp.csr_matrix]:
    """Direct sun on the patches that came in through the openings, per unit direct-normal
    illuminance [lx/lx]: per group, (n, r) CSR for suns (r, 3), traced light-first.

    From each sample point of an opening cell whose outer side faces the sun (s·ν < 0, ν
    the cell's normal into the room) the sun's flux through the point's area,
    Φ = E_dn |s·ν| dA τ_cell(θ) τ_out, goes in along −s: τ_out is the transmittance of the
    path from the cell toward the sun (obstructions, other panes: ``trace_transmission``;
    1 without tracing where nothing lies beyond the cell's plane, ``open_outside``), τ_cell
    the cell's own pane at that incidence. The ray deposits Φ on the first patch it hits
    (the side it hits), glazing included, and goes on through glazing and holes with their
    τ until something opaque stops it, or it crosses an opening into the room behind it
    (against the shadow ray's sense the opening ``trace_transmission`` would report: that
    opening's own points carry the light beyond it), or it leaves. A patch's irradiance is
    its flux over its area, so the flux through each cell is deposited in full, up to what
    leaves the scene or meets a black back face. The group is the cell's
    (``opening_group_of_cells``): the groups sum to the whole exactly.

    receive: (n,) bool, the patches whose sun this gives (default all; the others' flux
    is dropped: the patches that see the sky directly get theirs from
    ``patch_sun_per_unit``); outside_open: ``open_outside`` (default computed); fine:
    finer points on the same cells (``opening_samples(ds, OPENING_FINE_SAMPLES)``): where
    an overhang's or obstruction's shadow edge crosses a cell for a sun (``_edge_cells``),
    the cell's light for that sun is carried by these instead (none: no refinement).
    """
    d = np.asarray(directions, dtype=float)
    r, n = len(d), patches.n_patches
    c, per = ds.n_cells, samples.per_cell
    if len(samples.cell) == 0 or r == 0:
        return [sp.csr_matrix((n, r)) for _ in range(k)]
    if outside_open is None:
        outside_open = open_outside(ds, patches)
    keep = np.ones(n, dtype=bool) if receive is None else np.asarray(receive, dtype=bool)
    inv_area = np.where(keep, 1.0 / patches.area_m2, 0.0)
    cos_cell = -(d @ ds.cell_normal.T)  # (r, c): |s·ν| where the sun is on the cell's outer side
    origin_in = (samples.points_m + ds.offset_m * samples.normal).astype(np.float32)
    origin_out = samples.points_m - ds.offset_m * samples.normal
    fine_out = None if fine is None else fine.points_m - ds.offset_m * fine.normal
    pairs = None if fine is None else neighbouring_cells(ds)
    fine_in = None if fine is None else (fine.points_m + ds.offset_m * fine.normal).astype(np.float32)
    step = max(1, rays_per_batch // max(1, c * per))
    blocks: list[list] = [[] for _ in range(k)]
    for a in range(0, r, step):
        b = min(r, a + step)
        sun_c, cell_c = np.nonzero(cos_cell[a:b] > 0)
        cos = cos_cell[a + sun_c, cell_c]
        flux_c = ds.cell_area_m2[cell_c] * cos * _cell_transmittance(ds, cell_c, cos)  # (f,) per cell [lm/lx]
        pt = (cell_c[:, None] * per + np.arange(per)[None, :]).ravel()
        sun_i = np.repeat(sun_c, per)  # suns local to the batch
        flux = np.repeat(flux_c / per, per)
        origin, cell = origin_in[pt], samples.cell[pt]
        traced = np.flatnonzero(~outside_open[cell_c])
        if len(traced):
            rays = (traced[:, None] * per + np.arange(per)[None, :]).ravel()
            tau_out, _ = _shadow_rays(ds, origin_out[pt[rays]], d[a + sun_i[rays]])
            flux[rays] *= tau_out
            if fine is not None:  # an obstruction's shadow edge crosses these cells
                mixed = traced[
                    _edge_cells(
                        tau_out.reshape(len(traced), per), sun_c[traced], cell_c[traced], b - a, c, pairs
                    )
                ]
                flux[(mixed[:, None] * per + np.arange(per)[None, :]).ravel()] = 0.0
                fp = fine.per_cell
                f_pt = (cell_c[mixed][:, None] * fp + np.arange(fp)[None, :]).ravel()
                f_sun = np.repeat(sun_c[mixed], fp)
                f_flux = np.repeat(flux_c[mixed] / fp, fp) * _shadow_rays(ds, fine_out[f_pt], d[a + f_sun])[0]
                origin = np.concatenate([origin, fine_in[f_pt]])
                cell = np.concatenate([cell, fine.cell[f_pt]])
                sun_i = np.concatenate([sun_i, f_sun])
                flux = np.concatenate([flux, f_flux])
            lit = flux > 0
            origin, cell, sun_i, flux = origin[lit], cell[lit], sun_i[lit], flux[lit]
        bins = np.zeros(k * (b - a) * n)
        travel = (-d[a:b]).astype(np.float32)
        for patch, ray in _follow_inward(ds, origin, travel[sun_i], flux):
            key = sun_i[ray] * n + patch
            if k > 1:
                key += cell_group[cell[ray]] * ((b - a) * n)
            bins += np.bincount(key, weights=flux[ray] * inv_area[patch], minlength=len(bins))
        e = bins.reshape(k, b - a, n)
        for g in range(k):
            blocks[g].append(sp.csr_matrix(e[g].T))
    return [sp.hstack(x, format="csr") for x in blocks]


def neighbouring_cells(ds: DaylightScene) -> np.ndarray:
    """(m, 2) int pairs of cells of the same opening whose centroids lie within 1.5 cell
    sides (the largest cell's) of each other: a cell's neighbours on its grid, diagonals
    included."""
    from scipy.spatial import cKDTree

    if ds.n_cells < 2:
        return np.zeros((0, 2), dtype=np.int64)
    side = 1.5 * np.sqrt(ds.cell_area_m2.max())
    pairs = cKDTree(ds.cell_centroid_m).query_pairs(side, output_type="ndarray")
    return pairs[ds.cell_opening[pairs[:, 0]] == ds.cell_opening[pairs[:, 1]]].astype(np.int64)


def _edge_cells(
    tau: np.ndarray, sun: np.ndarray, cell: np.ndarray, r: int, c: int, pairs: np.ndarray
) -> np.ndarray:
    """Which of the (sun, cell) pairs (p,) with paths toward the sun τ (p, q) an
    obstruction's shadow edge may cross: their points disagree, or a neighbouring cell's
    (``neighbouring_cells``) points agree on another value (an edge that runs between the
    points of a cell, or along the cells' border, shows as a step between neighbours).
    returns (p,) bool"""
    lo, hi = tau.min(axis=1), tau.max(axis=1)
    mixed = lo != hi
    value = np.full((r, c), np.nan)
    value[sun, cell] = np.where(mixed, -1.0, lo)
    step = np.zeros((r, c), dtype=bool)
    if len(pairs):
        a, b = value[:, pairs[:, 0]], value[:, pairs[:, 1]]
        differ = (a != b) & ~np.isnan(a) & ~np.isnan(b)
        rows, which = np.nonzero(differ)
        step[rows, pairs[which, 0]] = True
        step[rows, pairs[which, 1]] = True
    return mixed | step[sun, cell]


def _follow_inward(ds: DaylightScene, origins_m: np.ndarray, travel: np.ndarray, flux: np.ndarray):
    """Yield (patch, ray) (m,) arrays: the patches that light rays from origins (m, 3)
    along ``travel`` (m, 3) meet, and which ray (index into the inputs) met each, as
    ``sun_through_openings`` describes; ``flux`` (m,) is updated in place by the panes'
    τ as rays pass them."""
    ray = np.arange(len(origins_m))
    o, t = origins_m, np.asarray(travel, dtype=np.float32)
    normal = ds.tri_normal.astype(np.float32)
    tri = first_hit(ds, o, t)  # triangles only; distances only for the few rays that go on
    for _ in range(MAX_CROSSINGS):
        hit = tri >= 0
        th = tri[hit]
        cos = np.einsum("ij,ij->i", t[hit], normal[th])
        side = np.where(cos < 0, ds.tri_side[th, 0], ds.tri_side[th, 1])
        ok = side >= 0
        yield side[ok], ray[hit][ok]
        go = np.flatnonzero(hit & ds.crossable[np.maximum(tri, 0)])
        if len(go) == 0:
            return
        _, dist = ds.tracer.intersect(o[go], t[go])
        tg = tri[go]
        cos_g = np.einsum("ij,ij->i", t[go], normal[tg]).astype(float)
        # the opening a shadow ray from beyond would report first: the light beyond is its
        entered = np.where(cos_g > 0, ds.tri_front_opening[tg], ds.tri_back_opening[tg])
        on = np.flatnonzero(entered < 0)
        go = go[on]
        flux[ray[go]] *= ds.tau_at(tg[on], cos_g[on])
        o = (o[go] + (dist[on] + ds.offset_m)[:, None] * t[go]).astype(np.float32)
        t, ray = t[go], ray[go]
        tri = first_hit(ds, o, t)


# --------------------------------------------------------------------------- cache


def _sun_cache_key(
    art_key: str,
    rho: np.ndarray,
    groups,
    opening_group,
    latitude_deg,
    north_deg,
    spacing,
    fine,
    settings,
    method=SUN_METHOD,
    samples_per_cell=OPENING_SAMPLES,
):
    doc = {
        "geometry": art_key,
        "reflectance": hashlib.sha256(np.ascontiguousarray(rho, dtype=float).tobytes()).hexdigest(),
        "groups": list(groups),
        "opening_group": opening_group.tolist(),
        "latitude_deg": float(latitude_deg),
        "north_deg": float(north_deg),
        "spacing_deg": float(spacing),
        "fine": int(fine),
        "tolerance": settings.tolerance,
        "max_iterations": settings.max_iterations,
        "method": method,
        "samples_per_cell": int(samples_per_cell) if method == "openings" else None,
        "seed": int(settings.seed) if method == "openings" else None,
    }
    return "sun:" + hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _load_nodes(path: Path | None, k: int, n: int):
    """Cached (nodes (r, 3), per-unit sensor values (k, r, n)) or empty ones."""
    empty = (np.zeros((0, 3), dtype=np.int64), np.zeros((k, 0, n)))
    if path is None or not path.exists():
        return empty
    try:
        with np.load(path, allow_pickle=False) as z:
            nodes, values = z["nodes"], z["values"]
    except (OSError, ValueError, KeyError):
        path.unlink(missing_ok=True)
        return empty
    if values.shape[0] != k or values.shape[2] != n or nodes.shape != (values.shape[1], 3):
        return empty
    return nodes, values


def _save_nodes(path: Path, nodes: np.ndarray, values: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
    os.close(fd)
    np.savez(tmp, nodes=nodes, values=values)
    os.replace(tmp, path)


# ---------------------------------------------------------------------------- the run


def hourly_sun_light(
    scene: Scene,
    sun: HourlySun,
    direct_normal_lx: np.ndarray,
    *,
    hours: np.ndarray | None = None,
    window_groups: Mapping[str, Sequence[str]] | None = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    cache_dir: str | Path | None = None,
    spacing_deg: float | None = DEFAULT_SUN_SPACING_DEG,
    latitude_deg: float | None = None,
    fine_points: int = SUN_FINE_POINTS,
    cache: GeometryCache | None = None,
    method: str = SUN_METHOD,
    samples_per_cell: int = OPENING_SAMPLES,
) -> SunLight:
    """Direct and interreflected sun at every sensor for the given weather records.

    sun: ``engine.annual.weather.sun_positions(weather)``; direct_normal_lx: (records,)
    E_dn [lx] (``perez_sky_vectors(...).direct_normal_lx``); hours: record indices
    (default: every record with the sun up and E_dn > 0; records with the sun down give
    0); window_groups: name -> opening names (aperture, transmitting surface or hole
    names); spacing_deg: lattice step of the representative suns [deg] (None: every hour
    its own, exact and slower); latitude_deg: the site's [deg] (``Weather.site``), which
    fixes the lattice's equatorial frame (default: fitted to the suns,
    ``fitted_latitude_deg``); fine_points: shadow rays (a Fibonacci lattice) on a patch
    the sun's shadow edge crosses (the patches that see the sky directly, and every patch
    with ``method="patches"``); cache: an in-memory geometry cache to share with the sky
    coefficients (else one on cache_dir); method: ``SUN_METHOD`` ("openings": light-first
    from the openings; "patches": each patch's own shadow rays); samples_per_cell: sun
    rays per opening cell with "openings" (``OPENING_SAMPLES``).
    """
    if method not in ("openings", "patches"):
        raise ValueError(f"method must be 'openings' or 'patches', got {method!r}")
    from ..pipeline import cached_geometry, glazing_tracer, material_arrays, progress_reporter

    report = progress_reporter(progress, cancel)
    dn = np.asarray(direct_normal_lx, dtype=float)
    if len(dn) != len(sun.altitude_deg):
        raise ValueError(f"direct_normal_lx: {len(dn)} values for {len(sun.altitude_deg)} sun positions")
    if hours is None:
        hours = np.flatnonzero(sun.up & (dn > 0))
    hours = np.asarray(hours, dtype=np.int64)
    settings = scene.settings.resolved()
    report("sun", 0.0)
    cache = cache if cache is not None else GeometryCache(cache_dir)
    art = cached_geometry(scene, settings, cache, progress=report)
    ds = glazing_tracer(scene, art)
    patches = art.patches
    rho, _ = material_arrays(scene, patches)
    groups = group_names(window_groups)
    opening_group = opening_group_index(ds, window_groups)
    k = len(groups)
    pts, nrm, slices = stacked_sensors(art.layouts)
    n = len(pts)

    up = sun.up[hours] & (dn[hours] > 0)
    live = hours[up]
    e_dn = dn[live]
    dirs = sun.directions(scene.north_deg)[live]
    direct = np.zeros((k, len(hours), n), dtype=np.float32)
    direct[:, up] = direct_sun_lx(ds, dirs, e_dn, pts, nrm, opening_group, k)
    report("sun", 0.1)

    if latitude_deg is None and spacing_deg is not None:
        latitude_deg = fitted_latitude_deg(sun)
    planes = ds.cell_normal[np.unique(ds.cell_opening, return_index=True)[1]] if ds.n_cells else None
    reps = representative_suns(dirs, latitude_deg or 0.0, scene.north_deg, spacing_deg, planes)
    values, skey = _node_values(
        scene,
        art,
        ds,
        patches,
        rho,
        groups,
        opening_group,
        reps,
        latitude_deg,
        settings,
        fine_points,
        cache_dir,
        report,
        method,
        samples_per_cell,
        cache,
    )
    total = direct.copy()
    for g in range(k):
        total[g, up] += (reps.weights @ values[g] * e_dn[:, None]).astype(np.float32)
    report("sun", 1.0)
    names = tuple(lay.name for lay in art.layouts)
    return SunLight(groups, hours, direct, total, names, slices, spacing_deg, len(reps.directions), skey)


def _node_values(
    scene,
    art,
    ds,
    patches,
    rho,
    groups,
    opening_group,
    reps,
    latitude_deg,
    settings,
    fine,
    cache_dir,
    report,
    method=SUN_METHOD,
    samples_per_cell=OPENING_SAMPLES,
    cache: GeometryCache | None = None,
):
    """Per-unit-E_dn reflected sun at the sensors (k, r, n) of each representative sun,
    from the disk cache where present; returns (values, cache key)."""
    k = len(groups)
    n = art.gather.weights.shape[0]
    path = None
    skey = ""
    if reps.nodes is not None:
        skey = _sun_cache_key(
            art.key,
            rho,
            groups,
            opening_group,
            latitude_deg,
            scene.north_deg,
            reps.spacing_deg,
            fine,
            settings,
            method,
            samples_per_cell,
        )
        if cache_dir is not None:
            path = Path(cache_dir) / f"{skey.replace(':', '-')}.npz"
    known_nodes, known_values = _load_nodes(path, k, n)
    r = len(reps.directions)
    values = np.zeros((k, r, n))
    todo = np.arange(r)
    if len(known_nodes):
        lookup = {tuple(x): q for q, x in enumerate(known_nodes.tolist())}
        at = np.array([lookup.get(tuple(x), -1) for x in reps.nodes.tolist()])
        have = at >= 0
        values[:, have] = known_values[:, at[have]]
        todo = np.flatnonzero(~have)
    if len(todo):
        sky_seen = sees_sky_directly(ds, patches)
        dirs = reps.directions[todo]
        if method == "patches":
            direct_patches = _patch_probe_sun(ds, patches, dirs, opening_group, k, fine, sky_seen, report)
        else:
            direct_patches = _light_first_sun(
                ds, patches, dirs, opening_group, k, fine, sky_seen, samples_per_cell, settings.seed, report
            )
        indirect = reflected_at_sensors(
            art, rho, direct_patches, settings, report=lambda f: report("sun", 0.9 + 0.1 * f), cache=cache
        )
        values[:, todo] = indirect.transpose(0, 2, 1)  # (k, s, r) -> (k, r, s)
        if path is not None:
            _save_nodes(
                path,
                np.concatenate([known_nodes, reps.nodes[todo]]),
                np.concatenate([known_values, values[:, todo]], axis=1),
            )
    return values, skey


def _patch_probe_sun(ds, patches, directions, opening_group, k, fine, sky_seen, report):
    """Per group (n, r) CSR: every patch's sun by its own shadow rays (``patch_sun_per_unit``)."""
    chunk = max(1, RAYS_PER_BATCH // max(1, SUN_DETECT_POINTS**2 * patches.n_patches // 2))
    e0 = [[] for _ in range(k)]  # per group, (n_patches, chunk) sparse E₀ per unit E_dn
    for c in range(0, len(directions), chunk):
        part = patch_sun_per_unit(
            ds, patches, directions[c : c + chunk], opening_group, k, fine, sky_seen=sky_seen
        )
        for g in range(k):
            e0[g].append(sp.csr_matrix(part[g].T))
        report("sun", 0.1 + 0.8 * min(1.0, (c + chunk) / len(directions)))
    return [sp.hstack(cols, format="csr") for cols in e0]


def _light_first_sun(ds, patches, directions, opening_group, k, fine, sky_seen, per_cell, seed, report):
    """Per group (n, r) CSR: the sun through the openings traced light-first
    (``sun_through_openings``) on every patch that sees no sky directly; the patches that
    do (exterior, site) by their own shadow rays (``patch_sun_per_unit``), all their sun."""
    cell_group = opening_group[ds.cell_opening] if ds.n_cells else np.zeros(0, dtype=np.int64)
    samples = opening_samples(ds, per_cell, seed)
    outside = open_outside(ds, patches)
    fine_samples = opening_samples(ds, OPENING_FINE_SAMPLES, seed + 1) if not outside.all() else None
    e0 = sun_through_openings(
        ds, patches, samples, directions, cell_group, k, ~sky_seen, outside, fine=fine_samples
    )
    report("sun", 0.6)
    if sky_seen.any():
        chunk = max(1, RAYS_PER_BATCH // max(1, SUN_DETECT_POINTS**2 * int(sky_seen.sum())))
        own = [[] for _ in range(k)]
        for c in range(0, len(directions), chunk):
            part = patch_sun_per_unit(
                ds, patches, directions[c : c + chunk], opening_group, k, fine, only=sky_seen
            )
            for g in range(k):
                own[g].append(sp.csr_matrix(part[g].T))
        e0 = [e + sp.hstack(o, format="csr") for e, o in zip(e0, own, strict=True)]
    report("sun", 0.9)
    return [e.tocsr() for e in e0]


def reflected_at_sensors(
    art, rho: np.ndarray, direct_patches, settings, report=None, cache: GeometryCache | None = None
) -> np.ndarray:
    """Interreflected light at the sensors (k, s, c) [lx per unit] of the direct light on
    the patches, per group (n, c) CSR [lx per unit]: G A⁻¹ ρE₀ (A = I − ρK).

    Up to ``DENSE_LU_MAX_PATCHES`` patches A is factorised once in single precision
    (``coefficients.dense_factorisation``, shared through ``cache`` with the sky
    coefficients of the same run; the sun's E₀ carries sampling errors of 1e-3, float32's
    rounding 1e-7 relative), then the adjoint Aᵀ Y = Gᵀ (one column per sensor) or the
    forward system (one per sun and group), whichever has fewer columns; beyond,
    ``coefficients.solve_columns``.
    """
    n = len(rho)
    gather = art.gather.weights

    def arrival():
        return art.form_factors.arrival_operator(art.patches.area_m2)

    if n > DENSE_LU_MAX_PATCHES:
        return solve_columns(arrival(), rho, direct_patches, gather, settings, report=report)[0]
    k, c, s = len(direct_patches), direct_patches[0].shape[1], gather.shape[0]
    lu = dense_factorisation(arrival, rho, cache=cache, cache_key=art.key)
    dtype = lu[0].dtype
    out = np.zeros((k, s, c))
    if s <= k * c:  # Y = A⁻ᵀ Gᵀ, the sky coefficients' own (the cache's)
        y = adjoint_gather(lu, gather, rho, cache=cache, cache_key=art.key)
        ry = np.asarray(rho, dtype=dtype)[:, None] * y  # (n, s)
        for g, e in enumerate(direct_patches):
            out[g] = (e.T.tocsr() @ ry).T
    else:
        for g, e in enumerate(direct_patches):
            rhs = (sp.diags(np.asarray(rho)) @ e).astype(dtype).toarray()
            out[g] = gather @ scipy.linalg.lu_solve(lu, rhs, check_finite=False)
    if report is not None:
        report(1.0)
    return out


def fitted_latitude_deg(sun: HourlySun, min_altitude_deg: float = 10.0) -> float:
    """The site's latitude [deg] from its hourly suns: the sun turns about the celestial
    pole, so every step between consecutive hours (a day's δ changes by < 0.02° an hour)
    is perpendicular to the pole; the pole is the least singular direction of those steps,
    signed so that the sky turns westward about it. Suns below ``min_altitude_deg`` are
    left out (refraction lifts them off their circle)."""
    d = sun.directions(0.0)
    high = sun.altitude_deg > min_altitude_deg
    step_s = np.diff(sun.instant_utc.astype("datetime64[s]").astype(np.int64))
    pairs = np.flatnonzero(high[:-1] & high[1:] & (step_s == 3600))
    if len(pairs) < 3:
        raise ValueError("too few consecutive hours with the sun up to fit the latitude: give latitude_deg")
    _, _, vt = np.linalg.svd(d[pairs + 1] - d[pairs], full_matrices=False)
    pole = vt[-1]
    if np.cross(d[pairs], d[pairs + 1]).sum(axis=0) @ pole > 0:  # the sky turns about −P
        pole = -pole
    return float(np.degrees(np.arcsin(np.clip(pole[2], -1.0, 1.0))))
