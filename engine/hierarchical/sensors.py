"""Sensor illuminance from a hierarchical solution, independent of the leaf size.

A sensor at p with unit normal n reads

    E(p) = E₀(p) + Σ_links F(p → s) B_s     [lx]

- E₀(p) evaluated **at the point** by ``engine.direct`` (as the uniform pipeline's
  sensors do: ``engine.sources.groups.direct_light``'s ``sensors_lx``), so the direct
  light is not read off a piecewise-constant leaf;
- the indirect part gathered from the elements' exitance B [lm/m²] through the
  hierarchy, the sensor being one more receiver: links from p to every root element are
  refined to the element's children while the irradiance they may carry, F̂(p → s) B_s
  with F̂ the exact unoccluded point-to-polygon form factor (``engine.contour``), exceeds
  ``tolerance_lx`` and s has children (the same BF oracle as element links, stated at a
  point). An accepted link's form factor is F̂ times the fraction of shadow rays from p
  to a 4 × 4 grid of points on s that arrive. With root clusters (``clusters``) the links
  start from every surface-side top instead and are refined down the cluster tree first
  (``point_cluster_stage``).
"""

from __future__ import annotations

import numpy as np

from ..contour import contour_form_factor
from ..kernels import point_element_form_factors
from ..rays import RayTracer, ray_offset_m
from .clusters import SEPARATION, RootClusters, box_corners, shaft_clear_fast
from .elements import Forest
from .links import element_boxes
from .solve import pull

BLOCK_PAIRS = 50_000
VISIBILITY_GRID = (
    np.stack(np.meshgrid(np.arange(4), np.arange(4), indexing="ij"), -1).reshape(-1, 2) + 0.5
) / 4
"""(16, 2) parameters (s, t) of the shadow-ray targets on an element (a 4 × 4 midpoint grid)."""


def element_exitance_lm_m2(forest: Forest, leaves: np.ndarray, leaf_exitance_lm_m2: np.ndarray) -> np.ndarray:
    """(e,) B [lm/m²] of every element: the leaves' values, area-weighted means above."""
    b = np.zeros(forest.n)
    b[leaves] = leaf_exitance_lm_m2
    return pull(forest, b)


def _in_front(
    forest: Forest, s: np.ndarray, points_m: np.ndarray, normals: np.ndarray, tol_m: float
) -> np.ndarray:
    """(k,) whether element s and point p can see each other: some corner of s strictly
    in front of p's tangent plane, and p strictly in front of s's plane."""
    poly = forest.polygons_m(s)
    corner_ahead = np.einsum("kqi,ki->kq", poly - points_m[:, None, :], normals).max(axis=1) > tol_m
    p_ahead = np.einsum("ki,ki->k", points_m - forest.origin_m[s], forest.normal[s]) > tol_m
    return corner_ahead & p_ahead


def _unoccluded(forest: Forest, s: np.ndarray, points_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(k,) F̂(p → s) [-], the exact unoccluded point-to-polygon form factor."""
    out = np.empty(len(s))
    for a in range(0, len(s), BLOCK_PAIRS):
        sl = slice(a, a + BLOCK_PAIRS)
        out[sl] = contour_form_factor(points_m[sl], normals[sl], forest.polygons_m(s[sl]))
    return out


def _visible_fraction(
    forest: Forest,
    s: np.ndarray,
    points_m: np.ndarray,
    tracer: RayTracer,
    offset_m: float,
    clusters: RootClusters | None = None,
) -> np.ndarray:
    """(k,) fraction of the 16 shadow rays from p to the VISIBILITY_GRID on s that arrive.
    With ``clusters`` a link whose shaft is clear (no surface but s's own has a box that
    meets the hull of p and s's box: ``clusters.shaft_clear``; p lies in front of s's
    plane, so no segment crosses s's own surface) gets 1 without rays."""
    out = np.ones(len(s))
    q = len(VISIBILITY_GRID)
    for a in range(0, len(s), BLOCK_PAIRS):
        ss, pp = s[a : a + BLOCK_PAIRS], points_m[a : a + BLOCK_PAIRS]
        todo = np.arange(len(ss))
        if clusters is not None:
            lo, hi = element_boxes(forest, ss)
            own = clusters.surface[forest.root_patch[ss]]
            clear = shaft_clear_fast(clusters, lo, hi, pp, pp, own, own, offset_m)
            todo = np.flatnonzero(~clear)
        st, pt = ss[todo], pp[todo]
        targets = forest.points_m(st, VISIBILITY_GRID) + offset_m * forest.normal[st, None, :]
        origins = np.repeat(pt, q, axis=0)
        blocked = tracer.occluded(origins, targets.reshape(-1, 3)).reshape(len(st), q)
        out[a + todo] = 1.0 - blocked.mean(axis=1)
    return out


def point_kernel_terms(
    cl: RootClusters, s: np.ndarray, points_m: np.ndarray, normals: np.ndarray
) -> np.ndarray:
    """(k, 4) w_j A_s K(p, q_j) [-] from points (k, 3) [m] facing ``normals`` (k, 3) to the
    quadrature points j of nodes s (k,) (``clusters``), cosines clipped at 0: their sum is
    F̂(p → s)."""
    d = cl.quad_m[s] - points_m[:, None, :]  # (k, 4, 3)
    d2 = np.einsum("kjx,kjx->kj", d, d)
    cos_p = np.maximum(np.einsum("kjx,kx->kj", d, normals), 0.0)
    cos_s = np.maximum(-np.einsum("kjx,kx->kj", d, cl.normal[s]), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(d2 > 0, cos_p * cos_s / (np.pi * d2 * d2), 0.0)
    return cl.area_m2[s][:, None] * cl.quad_w[s] * k


def point_cluster_stage(
    cl: RootClusters,
    node_exitance: np.ndarray,
    origin_m: np.ndarray,
    normals: np.ndarray,
    offset_m: float,
    tolerance_lx: float,
    separation: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Sensor links to cluster nodes, from every point to every surface-side top, refined
    down the cluster tree as element links are (``clusters``): a link to a cluster is
    accepted when the cluster lies wholly in front of the point's tangent plane, the point
    is more than ``separation`` × its radius from its centroid, F̂(p → s) B_s ≤
    ``tolerance_lx`` and nothing can stand between them (``clusters.shaft_clear``), its
    form factor the kernel F̂ (no shadow rays); otherwise the cluster is split, and a root
    reached goes on to the element stage (contour form factors, 16 shadow rays).

    node_exitance : (n+c, g) B of every node per group [lm/m²]
    returns ((k, g) gathered irradiance [lx], (m,) point and (m,) root of each candidate
    for the element stage, the number of cluster links)
    """
    n = cl.n_roots
    out = np.zeros((len(origin_m), node_exitance.shape[1]))
    total = node_exitance.sum(axis=1)
    i = np.repeat(np.arange(len(origin_m)), len(cl.tops))
    s = np.tile(cl.tops, len(origin_m))
    to_i, to_s = [], []
    links = 0
    while len(i):
        corner = np.einsum(
            "kqx,kx->kq", box_corners(cl.lo_m[s], cl.hi_m[s]) - origin_m[i][:, None, :], normals[i]
        )
        ahead = (corner.max(axis=1) > offset_m) & (
            np.einsum("kx,kx->k", origin_m[i] - cl.centroid_m[s], cl.normal[s]) > offset_m
        )
        wholly = corner.min(axis=1) > offset_m
        i, s, wholly = i[ahead], s[ahead], wholly[ahead]
        root = s < n
        to_i.append(i[root])
        to_s.append(s[root])
        i, s, wholly = i[~root], s[~root], wholly[~root]
        terms = point_kernel_terms(cl, s, origin_m[i], normals[i])
        f0 = terms.sum(axis=1)
        apart = np.linalg.norm(origin_m[i] - cl.centroid_m[s], axis=1) > separation * cl.radius_m[s]
        accept = apart & wholly & (f0 > 0) & (f0 * total[s] <= tolerance_lx)
        sa, pa = s[accept], origin_m[i[accept]]
        own = cl.surface[sa]
        accept[accept] = shaft_clear_fast(cl, cl.lo_m[sa], cl.hi_m[sa], pa, pa, own, own, offset_m)
        ki, ks = i[accept], s[accept]
        f = f0[accept]
        for c in range(out.shape[1]):
            out[:, c] += np.bincount(ki, weights=f * node_exitance[ks, c], minlength=len(origin_m))
        links += len(ki)
        i = np.repeat(i[~accept], 2)
        s = cl.children[s[~accept] - n].ravel()
    return out, np.concatenate(to_i), np.concatenate(to_s), links


def gathered_indirect_lx(
    forest: Forest,
    exitance_lm_m2: np.ndarray,
    points_m: np.ndarray,
    normals: np.ndarray,
    tracer: RayTracer,
    offset_m: float,
    tolerance_lx: float,
    clusters: RootClusters | None = None,
    separation: float = SEPARATION,
) -> tuple[np.ndarray, int]:
    """(k,) indirect illuminance [lx] at points (k, 3) [m] facing unit ``normals`` (k, 3),
    gathered through the hierarchy (module doc), and the number of links used.

    exitance_lm_m2 : (e,) B of every element (``element_exitance_lm_m2``), or (e, g) for g
        source groups at once (the oracle reads their sum); the answer is then (k, g)
    clusters : the solution's root clusters: links start from every surface-side top and
        are refined down the clusters first (``point_cluster_stage``); None: from every root
    """
    p = np.asarray(points_m, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    origin = p + offset_m * nrm
    b = np.asarray(exitance_lm_m2, dtype=float)
    cols = b.reshape(len(b), -1)
    total = cols.sum(axis=1)
    if clusters is None:
        roots = np.flatnonzero(forest.level == 0)
        i = np.repeat(np.arange(len(p)), len(roots))
        s = np.tile(roots, len(p))
        out = np.zeros((len(p), cols.shape[1]))
        links = 0
    else:
        node_b = clusters.node_values(cols[: clusters.n_roots])
        out, i, s, links = point_cluster_stage(
            clusters, node_b, origin, nrm, offset_m, tolerance_lx, separation
        )
    while len(i):
        ok, f0 = point_element_form_factors(
            origin[i], nrm[i], s, forest.origin_m, forest.edge_u_m, forest.edge_v_m, forest.normal, offset_m
        )  # the compiled ``_in_front`` and ``_unoccluded`` (engine.kernels)
        i, s, f0 = i[ok], s[ok], f0[ok]
        split = (f0 * total[s] > tolerance_lx) & (forest.first_child[s] >= 0)
        keep = ~split & (f0 > 0)
        ki, ks = i[keep], s[keep]
        f = f0[keep] * _visible_fraction(forest, ks, origin[ki], tracer, offset_m, clusters)
        for c in range(cols.shape[1]):
            out[:, c] += np.bincount(ki, weights=f * cols[ks, c], minlength=len(p))
        links += len(ki)
        i = np.repeat(i[split], 4)
        s = forest.children(s[split]).ravel()
    return out.reshape((len(p), *b.shape[1:])), links


def sensor_illuminance_lx(
    solution, sources, points_m: np.ndarray, normals: np.ndarray, tolerance_lx: float
) -> tuple[np.ndarray, np.ndarray]:
    """(E₀ (k,), indirect (k,)) [lx] at sensor points (k, 3) [m] facing unit ``normals``
    (k, 3) of a ``HierarchicalSolution``: E₀ at each point from ``sources``
    (``engine.direct`` light sources), the indirect gathered through the hierarchy with
    sensor-link tolerance ``tolerance_lx`` [lx] (module doc). Neither depends on the size
    of the leaf a point lies on; points need not lie on a surface."""
    from .direct import direct_at_points_lx

    tracer = RayTracer(solution.patches.vertices_m, solution.patches.triangles)
    offset = ray_offset_m(solution.patches.diagonal_m)
    b = element_exitance_lm_m2(solution.forest, solution.leaves, solution.exitance_lm_m2)
    e0 = direct_at_points_lx(sources, points_m, normals, tracer, offset)
    indirect, _ = gathered_indirect_lx(
        solution.forest, b, points_m, normals, tracer, offset, tolerance_lx, solution.clusters
    )
    return e0, indirect
