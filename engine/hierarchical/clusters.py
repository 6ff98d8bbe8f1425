"""Clusters of root elements, so that far-apart groups of roots link once (Smits, Arvo &
Greenberg 1994, "A clustering algorithm for radiosity in complex environments"), here
restricted to **coplanar** clusters.

Without clusters the first links are every ordered pair of roots: O(roots²) form-factor
estimates and shadow rays (docs/methods.md, "Limits"). Here the roots of each surface side
(one element of the coarse PatchSet, one side: one plane, one normal, one reflectance)
are the leaves of a binary k-d tree: a cluster is split at the median of its roots'
centres along the longest side of their bounding box. A cluster is thus a planar set of
roots with one normal and one ρ; it behaves as a large element in the gather and
push–pull (its exitance is the area-weighted mean of its roots', the irradiance a link
brings it lights every root of it), so the solve is unchanged.

**Node space.** Nodes 0 … n−1 are the roots themselves (elements 0 … n−1 of the forest:
roots precede every child), nodes n … n+c−1 the clusters. Accepted links between nodes
are *cluster links* (either end may be a root); a pair of two roots that the oracle does
not accept is handed to ``refine.refine_links`` as before (contour form factors, links
below the roots).

**Oracle.** Starting from every ordered pair of surface-side tops, a candidate pair (R, S)
is dropped when either lies wholly behind the other's plane (bounding boxes); it is
accepted when it lies wholly in front of both planes, the two are well separated,
|c_R − c_S| > ``SEPARATION`` × (r_R + r_S) (centroids c, bounding radii r), and the BF
oracle of ``refine`` holds, ρ_R F̂_RS B_S ≤ tolerance; and, unless nothing can stand
between them (``shaft_clear``), both have at most ``TRACE_MEMBERS`` roots. Otherwise the
node of larger radius is split into its two children (a pair of two roots goes to
``refine_links``). Every facing pair of roots is thus covered exactly once, by one cluster
link or one root candidate.

**Form factor of a cluster link.** F̂_RS = Σ_i w_i Σ_j A_j K(p_i, q_j), the point-to-point
kernel K = cos θ_p cos θ_q / (π d²) (each cosine clipped at 0) between quadrature points:
for a cluster its (up to) four grandchildren's centroids, weights their area shares; for a
root its 2 × 2 midpoints, weights ¼. Well separated, the kernel's error is O((r/d)²) of
the quadrature cells (docs/methods.md gives the measured error against the exhaustive
linking). F = F̂ when the shaft between the two is clear (no shadow rays at all), else
F̂ × the fraction of 16 stratified shadow rays that arrive (``pair_visibility``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels import cluster_pair_terms, shaft_clear_boxes
from ..rays import RayTracer
from .elements import MIDPOINTS, Forest

SEPARATION = 3.0
"""Well-separated pairs: |c_R − c_S| > SEPARATION × (r_R + r_S) [-]."""
STRATA = 4
"""Shadow-ray strata per node: a link between nodes casts STRATA² rays, one per pair of
strata (a quarter of each node's roots in k-d order, i.e. a quarter of its area)."""
TRACE_MEMBERS = 4
"""A pair whose shaft is not clear is a cluster link only when both ends have at most
this many roots (its visibility then comes from ``pair_visibility``'s rays); larger
pairs are split, so that no large link rests on a few rays."""
BLOCK_PAIRS = 100_000
"""Candidate pairs evaluated at once: bounds the temporaries (about 4 kB a pair)."""


@dataclass(frozen=True)
class RootClusters:
    """Coplanar k-d clusters over the n roots of a forest (module doc), c clusters.

    Arrays over all n + c nodes (roots first):

    centroid_m : (n+c, 3) float    area-weighted centre [m]
    normal : (n+c, 3) float        unit normal of the emitting side
    area_m2 : (n+c,) float
    radius_m : (n+c,) float        half the diagonal of the bounding box [m]
    lo_m, hi_m : (n+c, 3) float    bounding box of the node's polygons [m]
    reflectance : (n+c,) float     [-]
    quad_m : (n+c, 4, 3) float     quadrature points [m]
    quad_w : (n+c, 4) float        their weights (sum 1) [-]

    Arrays over the c clusters:

    children : (c, 2) int64        node indices
    start, stop : (c,) int64       the cluster's roots are ``order[start:stop]``

    order : (n,) int64             roots, each cluster's contiguous
    tops : (g,) int64              the top node of each surface side

    surface : (n+c,) int64          the scene surface each node lies on
    n_members : (n+c,) int64        its roots (1 for a root)
    occluder_lo_m, occluder_hi_m : (m, 3) float  bounding box of each surface's roots [m]
    """

    n_roots: int
    centroid_m: np.ndarray
    normal: np.ndarray
    area_m2: np.ndarray
    radius_m: np.ndarray
    lo_m: np.ndarray
    hi_m: np.ndarray
    reflectance: np.ndarray
    quad_m: np.ndarray
    quad_w: np.ndarray
    children: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    order: np.ndarray
    tops: np.ndarray
    surface: np.ndarray
    n_members: np.ndarray
    occluder_lo_m: np.ndarray
    occluder_hi_m: np.ndarray

    @property
    def n_nodes(self) -> int:
        return len(self.area_m2)

    @property
    def n_clusters(self) -> int:
        return len(self.start)

    def node_values(self, root_values: np.ndarray) -> np.ndarray:
        """(n+c,) area-weighted means over each node's roots of per-root values (n,) (or
        (n+c, g) for (n, g) values): a root's own value, a cluster's mean."""
        v = np.asarray(root_values, dtype=float)
        w = self.area_m2[: self.n_roots].reshape(-1, *([1] * (v.ndim - 1)))
        cs = np.concatenate([np.zeros((1, *v.shape[1:])), np.cumsum((w * v)[self.order], axis=0)])
        a = self.area_m2[self.n_roots :].reshape(-1, *([1] * (v.ndim - 1)))
        return np.concatenate([v, (cs[self.stop] - cs[self.start]) / a])

    def lift(self, node_values: np.ndarray) -> np.ndarray:
        """(n,) what each root receives from values on nodes (n+c,): its own plus those
        of every cluster it lies in (a link to a cluster lights all of it)."""
        y = np.asarray(node_values, dtype=float)
        n = self.n_roots
        acc = np.zeros(n + 1)
        np.add.at(acc, self.start, y[n:])
        np.add.at(acc, self.stop, -y[n:])
        out = y[:n].copy()
        out[self.order] += np.cumsum(acc[:n])
        return out


def root_bounds(forest: Forest, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(lo (n, 3), hi (n, 3)) bounding boxes of the first n elements' polygons [m]."""
    poly = forest.polygons_m(np.arange(n))
    return poly.min(axis=1), poly.max(axis=1)


def kd_order(centre_m: np.ndarray, group: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The k-d partition of points (n, 3) [m] within each group (n,) label.

    returns (order (n,), splits): ``splits[d]`` (k_d, 3) int64 rows (start, mid, stop) of the
    ranges of ``order`` split at depth d (each range of ≥ 2 points is split at its middle
    after sorting it along the longest side of its bounding box)."""
    n = len(centre_m)
    order = np.argsort(group, kind="stable")
    g = group[order]
    bounds = np.flatnonzero(np.r_[True, g[1:] != g[:-1], True])
    seg_start, seg_stop = bounds[:-1], bounds[1:]
    splits = []
    while True:
        big = seg_stop - seg_start >= 2
        if not big.any():
            return order, splits
        seg_id = np.repeat(np.arange(len(seg_start)), seg_stop - seg_start)
        c = centre_m[order]
        lo = np.minimum.reduceat(c, seg_start, axis=0)
        hi = np.maximum.reduceat(c, seg_start, axis=0)
        axis = np.argmax(hi - lo, axis=1)
        key = c[np.arange(n), axis[seg_id]]
        perm = np.lexsort((key, seg_id))
        order = order[perm]
        s, e = seg_start[big], seg_stop[big]
        mid = s + (e - s) // 2
        splits.append(np.stack([s, mid, e], axis=1))
        seg_start = np.sort(np.concatenate([seg_start, mid]))
        seg_stop = np.r_[seg_start[1:], n]


def build_clusters(forest: Forest, group: np.ndarray, surface: np.ndarray, n_roots: int) -> RootClusters:
    """The coplanar clusters over roots 0 … n_roots−1 of ``forest`` (module doc).

    group : (n_roots,) int  surface-side label of each root (one plane, normal and ρ each)
    surface : (n_roots,) int  the scene surface of each root (the occluders of ``shaft_clear``)
    """
    n = n_roots
    roots = np.arange(n)
    group = np.asarray(group)
    centre = forest.centre_m(roots)
    order, splits = kd_order(centre, group)
    # clusters: every split range, numbered in creation order (parents first)
    rng = np.concatenate(splits) if splits else np.zeros((0, 3), np.int64)
    c = len(rng)
    start, mid, stop = rng[:, 0], rng[:, 1], rng[:, 2]
    g_bounds = np.flatnonzero(np.r_[True, group[order][1:] != group[order][:-1], True])
    children = np.stack(
        [range_nodes(order, start, stop, start, mid), range_nodes(order, start, stop, mid, stop)], 1
    )
    tops = range_nodes(order, start, stop, g_bounds[:-1], g_bounds[1:])

    area = forest.area_m2[:n]
    cs_a = np.r_[0.0, np.cumsum(area[order])]
    cs_c = np.concatenate([np.zeros((1, 3)), np.cumsum((area[:, None] * centre)[order], axis=0)])
    c_area = cs_a[stop] - cs_a[start]
    lo_r, hi_r = root_bounds(forest, n)
    lo = np.concatenate([lo_r, range_reduce(np.minimum, lo_r[order], start, stop)])
    hi = np.concatenate([hi_r, range_reduce(np.maximum, hi_r[order], start, stop)])
    centroid = np.concatenate([centre, (cs_c[stop] - cs_c[start]) / c_area[:, None]])
    first = order[start] if c else np.zeros(0, np.int64)
    normal = np.concatenate([forest.normal[:n], forest.normal[first]])
    rho = np.concatenate([forest.reflectance[:n], forest.reflectance[first]])
    all_area = np.concatenate([area, c_area])

    # quadrature: a root's 2 × 2 midpoints; a cluster's grandchildren (a child that is a
    # root stands for itself twice, at half its weight)
    quad_nodes = np.zeros((c, 4), np.int64)
    quad_share = np.zeros((c, 4))
    for j in range(2):
        ch = children[:, j]
        is_c = ch >= n
        gc = np.where(is_c[:, None], children[np.maximum(ch - n, 0)], ch[:, None])
        quad_nodes[:, 2 * j : 2 * j + 2] = gc
        quad_share[:, 2 * j : 2 * j + 2] = np.where(is_c[:, None], all_area[gc], 0.5 * all_area[ch][:, None])
    quad_w = np.concatenate([np.full((n, 4), 0.25), quad_share / c_area[:, None]])
    quad_m = np.concatenate([forest.points_m(roots, MIDPOINTS), centroid[quad_nodes]])
    surface = np.asarray(surface, np.int64)
    m = int(surface.max(initial=-1)) + 1
    occ_lo = np.full((m, 3), np.inf)
    occ_hi = np.full((m, 3), -np.inf)
    np.minimum.at(occ_lo, surface, lo_r)
    np.maximum.at(occ_hi, surface, hi_r)
    return RootClusters(
        n_roots=n,
        centroid_m=centroid,
        normal=normal,
        area_m2=all_area,
        radius_m=0.5 * np.linalg.norm(hi - lo, axis=1),
        lo_m=lo,
        hi_m=hi,
        reflectance=rho,
        quad_m=quad_m,
        quad_w=quad_w,
        children=children,
        start=start.astype(np.int64),
        stop=stop.astype(np.int64),
        order=order.astype(np.int64),
        tops=tops,
        surface=np.concatenate([surface, surface[first]]),
        n_members=np.concatenate([np.ones(n, np.int64), stop - start]),
        occluder_lo_m=occ_lo,
        occluder_hi_m=occ_hi,
    )


def range_nodes(
    order: np.ndarray, start: np.ndarray, stop: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """(k,) the node of each range [a, b) of ``order`` (k,): the root for a range of one,
    else the cluster whose range it is (clusters (c,) ``start``, ``stop``)."""
    n = len(order)
    key = start * (n + 1) + stop
    sort = np.argsort(key)
    found = (
        sort[np.minimum(np.searchsorted(key[sort], a * (n + 1) + b), max(len(key) - 1, 0))] if len(key) else a
    )
    return np.where(b - a == 1, order[np.minimum(a, n - 1)], n + found).astype(np.int64)


def range_reduce(ufunc, values: np.ndarray, start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """(k, ...) ``ufunc`` reduced over values[start:stop] for each range (k,) (stop > start)."""
    if len(start) == 0:
        return np.zeros((0, *values.shape[1:]))
    padded = np.concatenate([values, values[:1]])
    return ufunc.reduceat(padded, np.stack([start, stop], 1).ravel(), axis=0)[::2]


def kernel_terms(cl: RootClusters, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(k, 4, 4) w_i w_j A_s K(p_i, q_j) [-] between the quadrature points i of nodes r and
    j of nodes s (k,) (module doc), cosines clipped at 0: their sum is F̂_rs."""
    p, q = cl.quad_m[r], cl.quad_m[s]  # (k, 4, 3)
    nr, ns = cl.normal[r], cl.normal[s]
    dx, dy, dz = (q[:, None, :, x] - p[:, :, None, x] for x in range(3))  # (k, 4, 4) each
    d2 = dx * dx + dy * dy + dz * dz
    cos_r = np.maximum(dx * nr[:, 0, None, None] + dy * nr[:, 1, None, None] + dz * nr[:, 2, None, None], 0.0)
    cos_s = np.maximum(
        -(dx * ns[:, 0, None, None] + dy * ns[:, 1, None, None] + dz * ns[:, 2, None, None]), 0.0
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(d2 > 0, cos_r * cos_s / (np.pi * d2 * d2), 0.0)
    w = cl.quad_w[r][:, :, None] * cl.quad_w[s][:, None, :]
    return (cl.area_m2[s][:, None, None] * w) * k


def kernel_form_factors(cl: RootClusters, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(k,) F̂_rs [-] between nodes r and s (k,): the sum of ``kernel_terms``."""
    return kernel_terms(cl, r, s).sum(axis=(1, 2))


def box_corners(lo_m: np.ndarray, hi_m: np.ndarray) -> np.ndarray:
    """(k, 8, 3) corners of boxes lo, hi (k, 3) [m]."""
    pick = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)], bool)
    return np.where(pick[None], hi_m[:, None, :], lo_m[:, None, :])


def plane_extent(
    cl: RootClusters, boxes: np.ndarray, planes: np.ndarray, tol_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """((k,) whether some corner of box ``boxes`` (k,) lies more than ``tol_m`` in front of
    the plane of node ``planes`` (k,), (k,) whether every corner does): the signed
    distances of a box's corners span its centre's ± Σ |n_x| h_x (h the half sides)."""
    n = cl.normal[planes]
    centre = np.einsum("kx,kx->k", 0.5 * (cl.lo_m[boxes] + cl.hi_m[boxes]) - cl.centroid_m[planes], n)
    half = np.einsum("kx,kx->k", 0.5 * (cl.hi_m[boxes] - cl.lo_m[boxes]), np.abs(n))
    return centre + half > tol_m, centre - half > tol_m


def nodes_facing(
    cl: RootClusters, r: np.ndarray, s: np.ndarray, tol_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """((k,) whether nodes r and s may see each other: some corner of each one's bounding
    box lies more than ``tol_m`` in front of the other's plane (conservative); (k,) whether
    each lies wholly in front of the other's plane (every corner): the kernel estimate is
    used only then, a pair that straddles a plane is split)."""
    s_some, s_all = plane_extent(cl, s, r, tol_m)
    r_some, r_all = plane_extent(cl, r, s, tol_m)
    return s_some & r_some, s_all & r_all


def shaft_clear(
    cl: RootClusters,
    lo_a: np.ndarray,
    hi_a: np.ndarray,
    lo_b: np.ndarray,
    hi_b: np.ndarray,
    own: tuple[np.ndarray, ...],
    tol_m: float,
) -> np.ndarray:
    """(k,) whether nothing can stand between two boxes (lo_a, hi_a) and (lo_b, hi_b)
    (k, 3) [m]: no surface but the pair's own (``own``: (k,) surface indices, one or two
    arrays) has a bounding box that meets the convex hull of the two boxes (the *shaft*
    that holds every segment between them; Haines & Wallace 1994, shaft culling). Then
    the pair is wholly visible.

    Conservative separating-axis test: a surface's box is clear of the shaft when their
    projections are disjoint (by more than ``tol_m``) on one of six axes, the three
    coordinate axes and the cross products of the line between the boxes' centres with
    them; a box that no axis separates counts as an occluder."""
    k = len(lo_a)
    if k == 0:
        return np.zeros(0, bool)
    lo, hi = np.minimum(lo_a, lo_b), np.maximum(hi_a, hi_b)
    # the coordinate axes: the boxes' common bounding box
    meets = (
        (cl.occluder_lo_m[None] < hi[:, None] - tol_m) & (cl.occluder_hi_m[None] > lo[:, None] + tol_m)
    ).all(axis=2)
    surf = np.arange(len(cl.occluder_lo_m))[None, :]
    for o in own:
        meets &= surf != o[:, None]
    pk, pm = np.nonzero(meets)
    if len(pk):  # the three cross axes, only for the surfaces that box does not clear
        c_a, c_b = 0.5 * (lo_a[pk] + hi_a[pk]), 0.5 * (lo_b[pk] + hi_b[pk])
        d = c_b - c_a
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
        axes = np.cross(d[:, None, :], np.eye(3)[None])  # (p, 3, 3)
        absx = np.abs(axes)

        def interval(lo_m, hi_m):  # projections of boxes (p, 3) on the axes: centre, radius
            return np.einsum("pax,px->pa", axes, 0.5 * (lo_m + hi_m)), np.einsum(
                "pax,px->pa", absx, 0.5 * (hi_m - lo_m)
            )

        ca, ra = interval(lo_a[pk], hi_a[pk])
        cb, rb = interval(lo_b[pk], hi_b[pk])
        co, ro = interval(cl.occluder_lo_m[pm], cl.occluder_hi_m[pm])
        scale = tol_m * np.linalg.norm(axes, axis=2)
        h_lo, h_hi = np.minimum(ca - ra, cb - rb), np.maximum(ca + ra, cb + rb)
        apart = ((co + ro < h_lo + scale) | (co - ro > h_hi - scale)).any(axis=1)
        meets[pk[apart], pm[apart]] = False
    return ~meets.any(axis=1)


def pair_terms(
    cl: RootClusters, r: np.ndarray, s: np.ndarray, tol_m: float, separation: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """((k,) whether node pairs (r, s) (k,) may see each other (``nodes_facing``), (k,)
    whether they lie wholly in front of each other's planes and are well separated,
    |c_r − c_s| > ``separation`` × (r_r + r_s), (k,) F̂_rs (``kernel_form_factors``) for
    those, else 0 [-]), by the compiled kernel ``engine.kernels.cluster_pair_terms``."""
    return cluster_pair_terms(
        np.ascontiguousarray(r, np.int64), np.ascontiguousarray(s, np.int64), cl.lo_m, cl.hi_m, cl.centroid_m,
        cl.normal, cl.radius_m, cl.quad_m, cl.quad_w, cl.area_m2, float(tol_m), float(separation),
    )  # fmt: skip


def shaft_clear_fast(
    cl: RootClusters,
    lo_a: np.ndarray,
    hi_a: np.ndarray,
    lo_b: np.ndarray,
    hi_b: np.ndarray,
    own_a: np.ndarray,
    own_b: np.ndarray,
    tol_m: float,
) -> np.ndarray:
    """``shaft_clear`` with own surfaces ``own_a``, ``own_b`` (k,) (the same array twice
    for one), by the compiled kernel ``engine.kernels.shaft_clear_boxes``: pair by pair,
    stopping at the first occluder that meets the shaft (no (k, surfaces) temporaries)."""
    c = np.ascontiguousarray
    return shaft_clear_boxes(
        c(lo_a, float), c(hi_a, float), c(lo_b, float), c(hi_b, float), c(own_a, np.int64), c(own_b, np.int64),
        cl.occluder_lo_m, cl.occluder_hi_m, float(tol_m),
    )  # fmt: skip


def hashed_uniforms(keys: np.ndarray, count: int) -> np.ndarray:
    """(k, count) numbers in [0, 1) that depend only on each key (k,) uint64 and their
    position (splitmix64's finaliser), so that a link's rays do not depend on the order or
    the blocks the links are evaluated in."""
    with np.errstate(over="ignore"):
        x = np.asarray(keys, np.uint64)[:, None] * np.uint64(0x9E3779B97F4A7C15) + (
            np.arange(1, count + 1, dtype=np.uint64)[None, :] * np.uint64(0xD1B54A32D192ED03)
        )
        x ^= x >> np.uint64(30)
        x *= np.uint64(0xBF58476D1CE4E5B9)
        x ^= x >> np.uint64(27)
        x *= np.uint64(0x94D049BB133111EB)
        x ^= x >> np.uint64(31)
    return (x >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def stratified_points(cl: RootClusters, forest: Forest, nodes: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(k, STRATA, 3) random points [m] on nodes (k,), one in each of the STRATA strata,
    from uniforms u (k, STRATA, 3): a root of the stratum (by its position in the node's
    k-d order), then a point (s, t) on it, ``INSET`` off its edges (a root alone: one
    point in each of its quarters)."""
    n = cl.n_roots
    is_c = nodes >= n
    c = np.maximum(nodes - n, 0)
    start = np.where(is_c, cl.start[c], 0)
    size = np.where(is_c, cl.stop[c] - cl.start[c], 1)
    j = np.arange(STRATA)[None, :]
    pos = start[:, None] + np.minimum(
        ((j + u[:, :, 0]) * size[:, None] / STRATA).astype(np.int64), size[:, None] - 1
    )
    root = np.where(is_c[:, None], cl.order[np.minimum(pos, n - 1)], nodes[:, None])
    st = INSET + (1 - 2 * INSET) * u[:, :, 1:]
    if (~is_c).any():  # a root alone: its strata are its quarters
        st = np.where(is_c[:, None, None], st, 0.5 * (QUARTER_ORIGINS[None] + st))
    return forest.origin_m[root] + st[..., :1] * forest.edge_u_m[root] + st[..., 1:] * forest.edge_v_m[root]


INSET = 0.15
"""Random points keep this share of a root's sides off its edges (rays from a point on a
room's edge would graze the surface next to it) [-]."""
QUARTER_ORIGINS = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
"""Twice the (s, t) origins of a root's four quarters (its strata when it is a link's end)."""


def pair_visibility(
    cl: RootClusters, forest: Forest, r: np.ndarray, s: np.ndarray, tracer: RayTracer, offset_m: float
) -> np.ndarray:
    """(k,) visibility V_rs [-] of node pairs (k,): the fraction of STRATA² shadow rays
    that arrive, between random points on the two, one ray per pair of strata
    (``stratified_points``, seeded by the pair: the same rays in any block)."""
    if len(r) == 0:
        return np.zeros(0)
    key = r.astype(np.uint64) * np.uint64(cl.n_nodes) + s.astype(np.uint64)
    u = hashed_uniforms(key, 6 * STRATA).reshape(len(r), 2, STRATA, 3)
    pr = stratified_points(cl, forest, r, u[:, 0]) + offset_m * cl.normal[r][:, None, :]
    ps = stratified_points(cl, forest, s, u[:, 1]) + offset_m * cl.normal[s][:, None, :]
    o = np.broadcast_to(pr[:, :, None, :], (len(r), STRATA, STRATA, 3)).reshape(-1, 3)
    t = np.broadcast_to(ps[:, None, :, :], (len(r), STRATA, STRATA, 3)).reshape(-1, 3)
    return 1.0 - tracer.occluded(o, t).reshape(len(r), -1).mean(axis=1)


@dataclass(frozen=True)
class ClusterLinking:
    """What the cluster stage hands on: accepted cluster links in node space (receiver,
    source, form_factor F with visibility, unoccluded F̂; as ``refine.Links``) and the
    candidate root pairs (receiver, source) for ``refine_links``."""

    links: object
    root_receiver: np.ndarray
    root_source: np.ndarray


def split_pairs(cl: RootClusters, r: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Replace each pair by the two pairs of the larger-radius cluster's children (the
    cluster if only one of the two is one)."""
    n = cl.n_roots
    r_c, s_c = r >= n, s >= n
    split_r = r_c & (~s_c | (cl.radius_m[r] >= cl.radius_m[s]))
    rr = np.concatenate([cl.children[r[split_r] - n].ravel(), np.repeat(r[~split_r], 2)])
    ss = np.concatenate([np.repeat(s[split_r], 2), cl.children[s[~split_r] - n].ravel()])
    return rr, ss


def link_clusters(
    cl: RootClusters,
    forest: Forest,
    receiver: np.ndarray,
    source: np.ndarray,
    node_exitance_lm_m2: np.ndarray,
    tolerance_lm_m2: float,
    tracer: RayTracer,
    offset_m: float,
    separation: float = SEPARATION,
    block: int = BLOCK_PAIRS,
    trace_members: int = TRACE_MEMBERS,
) -> ClusterLinking:
    """Refine candidate node pairs (module doc) until each is a cluster link, dropped, or a
    pair of roots. Candidates are evaluated in blocks of ``block`` pairs (memory bounded
    by the block, not by the number of pairs; the result does not depend on it).

    node_exitance_lm_m2 : (n+c,) B of every node (``RootClusters.node_values``)
    """
    from .refine import Links

    n = cl.n_roots
    acc_r, acc_s, acc_f, ray_r, ray_s, ray_f = [], [], [], [], [], []
    roots_r, roots_s = [], []
    r, s = np.asarray(receiver, np.int64), np.asarray(source, np.int64)
    while len(r):
        next_r, next_s = [], []
        for a in range(0, len(r), block):
            rb, sb = r[a : a + block], s[a : a + block]
            ok, accept, f0 = pair_terms(cl, rb, sb, offset_m, separation)
            rb, sb, accept, f0 = rb[ok], sb[ok], accept[ok], f0[ok]
            accept &= (f0 > 0) & (cl.reflectance[rb] * f0 * node_exitance_lm_m2[sb] <= tolerance_lm_m2)
            clear = np.zeros(len(rb), bool)
            ra, sa = rb[accept], sb[accept]
            clear[accept] = shaft_clear_fast(
                cl,
                cl.lo_m[ra],
                cl.hi_m[ra],
                cl.lo_m[sa],
                cl.hi_m[sa],
                cl.surface[ra],
                cl.surface[sa],
                offset_m,
            )
            few = (cl.n_members[rb] <= trace_members) & (cl.n_members[sb] <= trace_members)
            accept &= clear | few
            traced = accept & ~clear
            acc_r.append(rb[accept & clear])
            acc_s.append(sb[accept & clear])
            acc_f.append(f0[accept & clear])
            ray_r.append(rb[traced])
            ray_s.append(sb[traced])
            ray_f.append(f0[traced])
            both_roots = ~accept & (rb < n) & (sb < n)
            roots_r.append(rb[both_roots])
            roots_s.append(sb[both_roots])
            split = ~accept & ~both_roots
            nr, ns = split_pairs(cl, rb[split], sb[split])
            next_r.append(nr)
            next_s.append(ns)
        r, s = np.concatenate(next_r), np.concatenate(next_s)
    kr, ks, tr_, ts = (
        np.concatenate(x).astype(np.int64) if x else np.zeros(0, np.int64)
        for x in (acc_r, acc_s, ray_r, ray_s)
    )
    kr, ks = np.r_[kr, tr_], np.r_[ks, ts]
    f0 = np.concatenate(acc_f + ray_f) if acc_f else np.zeros(0)
    vis = np.ones(len(kr))
    m = len(kr) - len(tr_)
    vis[m:] = np.concatenate(
        [
            pair_visibility(cl, forest, tr_[a : a + block], ts[a : a + block], tracer, offset_m)
            for a in range(0, len(tr_), block)
        ]
        or [np.zeros(0)]
    )
    # links whose rays were all blocked stay (F = 0): a later round, with more light,
    # may have to refine them into links that see part of the way
    links = Links(kr, ks, f0 * vis, f0)
    rr = np.concatenate(roots_r) if roots_r else np.zeros(0, np.int64)
    rs = np.concatenate(roots_s) if roots_s else np.zeros(0, np.int64)
    return ClusterLinking(links, rr.astype(np.int64), rs.astype(np.int64))


def top_pairs(cl: RootClusters) -> tuple[np.ndarray, np.ndarray]:
    """Every ordered pair of distinct surface-side tops (receiver, source)."""
    rr, ss = np.meshgrid(cl.tops, cl.tops, indexing="ij")
    off = rr != ss
    return rr[off], ss[off]


@dataclass(frozen=True)
class HierarchyGather:
    """The gather E = G B of a hierarchical solution (``solve.push_pull`` applies it with
    ``@``): element links (``elements``, CSR (e, e)) plus, with clusters, cluster links
    (``nodes``, CSR (n+c, n+c)) read from node exitances (``RootClusters.node_values`` of
    the roots' B) and lifted onto the roots (``RootClusters.lift``)."""

    elements: object
    clusters: RootClusters | None = None
    nodes: object | None = None

    def __matmul__(self, b: np.ndarray) -> np.ndarray:
        out = self.elements @ b
        if self.clusters is not None and self.nodes is not None and self.nodes.nnz:
            n = self.clusters.n_roots
            out[:n] += self.clusters.lift(self.nodes @ self.clusters.node_values(b[:n]))
        return out
