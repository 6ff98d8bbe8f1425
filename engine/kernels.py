"""Compiled inner loops of the form-factor stage (numba, ``nogil``).

Per ray the form-factor stage does a handful of arithmetic operations around each Embree
query: make the ray, find which side of which patch it hit, count it. In numpy each of
those is a pass over memory that also holds the GIL, so on a 2-core machine the bookkeeping
cost as much as the tracing. These kernels do the same arithmetic in one pass, without the
GIL, so chunks run truly in parallel next to Embree. They compute exactly what the numpy
code they replace computed (``tests/engine/test_kernels.py`` checks them against it).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(nogil=True, cache=True, fastmath=True)
def hemisphere_rays(idx, base, shift, origin, edge_u, edge_v, t1, t2, normal, offset, origins_out, dirs_out):
    """Rays of parallelogram patches: stratified points (bilinear map) and cosine-weighted
    directions from one shifted Sobol' set per patch.

    idx : (k,) patches; base : (5, r) float32 Sobol' points; shift : (5, n) float32
    per-patch Cranley–Patterson shifts (dimension 0, the triangle choice, is unused here);
    origin, edge_u, edge_v, t1, t2, normal : (n, 3) float32; offset : ray offset [m]
    origins_out, dirs_out : (k * r, 3) float32, filled in emitter-major order

    Each patch's frame is read once into locals: the compiler cannot keep it in registers
    itself (the outputs might alias the inputs), and re-reading it per ray cost a third of
    the kernel's time. Per ray, the arithmetic is the same expressions in the same order.
    """
    r = base.shape[1]
    two_pi = 2.0 * np.pi
    # φ = 2π((b + s) mod 1): the shift is a rotation, so cos φ and sin φ come from the
    # angle-sum identities, with no trigonometry per ray
    cb = np.cos(two_pi * base[4]).astype(np.float32)
    sb = np.sin(two_pi * base[4]).astype(np.float32)
    b1, b2, b3 = base[1], base[2], base[3]
    for a in range(idx.shape[0]):
        p = idx[a]
        cs = np.float32(np.cos(two_pi * shift[4, p]))
        ss = np.float32(np.sin(two_pi * shift[4, p]))
        s1, s2, s3 = shift[1, p], shift[2, p], shift[3, p]
        o0, o1, o2 = origin[p, 0], origin[p, 1], origin[p, 2]
        eu0, eu1, eu2 = edge_u[p, 0], edge_u[p, 1], edge_u[p, 2]
        ev0, ev1, ev2 = edge_v[p, 0], edge_v[p, 1], edge_v[p, 2]
        a0, a1, a2 = t1[p, 0], t1[p, 1], t1[p, 2]
        c0, c1, c2 = t2[p, 0], t2[p, 1], t2[p, 2]
        n0, n1, n2 = normal[p, 0], normal[p, 1], normal[p, 2]
        for j in range(r):
            u1 = b1[j] + s1
            u2 = b2[j] + s2
            u3 = b3[j] + s3
            if u1 >= 1:
                u1 -= 1
            if u2 >= 1:
                u2 -= 1
            if u3 >= 1:
                u3 -= 1
            rad = np.sqrt(u3)
            z = np.sqrt(max(np.float32(1.0) - u3, np.float32(0.0)))
            x = rad * (cb[j] * cs - sb[j] * ss)
            y = rad * (sb[j] * cs + cb[j] * ss)
            i = a * r + j
            origins_out[i, 0] = o0 + u1 * eu0 + u2 * ev0 + offset * n0
            origins_out[i, 1] = o1 + u1 * eu1 + u2 * ev1 + offset * n1
            origins_out[i, 2] = o2 + u1 * eu2 + u2 * ev2 + offset * n2
            dirs_out[i, 0] = x * a0 + y * c0 + z * n0
            dirs_out[i, 1] = x * a1 + y * c1 + z * n1
            dirs_out[i, 2] = x * a2 + y * c2 + z * n2


@njit(nogil=True, cache=True)
def count_hits_block(tri, dirs, front_normal, side, k, rays, n, order=None):
    """Classify and count one chunk of first hits, as a block of CSR rows.

    tri : (k * rays,) hit triangle, -1 for a miss; dirs : (k * rays, 3) ray directions
    front_normal : (t, 3) float32; side : (t, 2) int32 patch on the front / back side of
    each triangle (-2 for the black back of a one-sided surface)
    order : (rays,) int, optional: the rays of each row were traced in this order (slot j
    holds the row's ray ``order[j]``); the columns then come in the order of first hit
    over ``order[j] = 0, 1, ...``, exactly as if the rays had been traced in that order
    returns (entries per row (k,), columns (m,) int32 in order of first hit within each
    row (deterministic, not sorted), fractions count / rays (m,) float64, misses per row
    (k,), back-face hits per row (k,))

    Two passes per row: first the patch seen by each ray (independent iterations, so the
    processor overlaps their cache misses on the triangle arrays), then the counts.
    """
    scratch = np.zeros(n, np.int32)
    touched = np.empty(rays, np.int32)
    seen = np.empty(rays, np.int32)
    per_row = np.zeros(k, np.int64)
    cols = np.empty(k * rays, np.int32)
    fractions = np.empty(k * rays, np.float64)
    escape = np.zeros(k, np.int64)
    back = np.zeros(k, np.int64)
    pos = 0
    for row in range(k):
        first = row * rays
        misses = 0
        for j in range(rays):
            i = first + j
            slot = j if order is None else order[j]
            t = tri[i]
            if t < 0:
                misses += 1
                seen[slot] = -1
            else:
                dot = (
                    dirs[i, 0] * front_normal[t, 0]
                    + dirs[i, 1] * front_normal[t, 1]
                    + dirs[i, 2] * front_normal[t, 2]
                )
                seen[slot] = side[t, 0] if dot < 0 else side[t, 1]
        seen_here = 0
        backs = 0
        for j in range(rays):
            s = seen[j]
            if s < 0:  # a miss (counted above), -2 a black back face, -3 a hole
                if s == -2:
                    backs += 1
                continue
            if scratch[s] == 0:
                touched[seen_here] = s
                seen_here += 1
            scratch[s] += 1
        for q in range(seen_here):
            col = touched[q]
            cols[pos] = col
            fractions[pos] = scratch[col] / rays
            scratch[col] = 0
            pos += 1
        per_row[row] = seen_here
        escape[row] = misses
        back[row] = backs
    return per_row, cols[:pos], fractions[:pos], escape, back


@njit(nogil=True, cache=True)
def sum_hits_block(tri, dirs, front_normal, side, k, weights, n):
    """Sum the weights of one chunk of first hits by the patch seen, as CSR rows.

    tri : (k * r,) hit triangle, -1 for a miss; dirs : (k * r, 3) ray directions;
    front_normal : (t, 3) float32; side : (t, 2) int32 patch on the front / back of each
    triangle (-2 for the black back of a one-sided surface, -3 nothing: a hole, skipped as
    ``count_hits_block`` skips it); weights : (r,) float64 weight
    of each ray of a row (the pixel's delta form factor over the sample points)
    returns (entries per row (k,), columns (e,) int32 in order of first hit, summed
    weights (e,) float64, escaped weight per row (k,), back-face weight per row (k,))
    """
    rays = weights.shape[0]
    acc = np.zeros(n, np.float64)
    hit_any = np.zeros(n, np.bool_)
    touched = np.empty(min(rays, n), np.int32)
    per_row = np.zeros(k, np.int64)
    cols = np.empty(k * min(rays, n), np.int32)
    values = np.empty(k * min(rays, n), np.float64)
    escape = np.zeros(k, np.float64)
    back = np.zeros(k, np.float64)
    pos = 0
    for row in range(k):
        seen_here = 0
        for j in range(rays):
            i = row * rays + j
            t = tri[i]
            w = weights[j]
            if t < 0:
                escape[row] += w
                continue
            dot = (
                dirs[i, 0] * front_normal[t, 0]
                + dirs[i, 1] * front_normal[t, 1]
                + dirs[i, 2] * front_normal[t, 2]
            )
            s = side[t, 0] if dot < 0 else side[t, 1]
            if s < 0:  # -2 the black back of a one-sided surface; -3 a hole (crossed)
                if s == -2:
                    back[row] += w
                continue
            if not hit_any[s]:
                hit_any[s] = True
                touched[seen_here] = s
                seen_here += 1
            acc[s] += w
        for q in range(seen_here):
            col = touched[q]
            cols[pos] = col
            values[pos] = acc[col]
            acc[col] = 0.0
            hit_any[col] = False
            pos += 1
        per_row[row] = seen_here
    return per_row, cols[:pos].copy(), values[:pos].copy(), escape, back


@njit(nogil=True, cache=True)
def transpose_product_rows(indptr, indices, data, v, lo, hi, out):
    """out += (rows lo..hi-1 of F)ᵀ v: for each row j and entry F_ji, out[i] += F_ji v[j].

    indptr, indices, data : CSR arrays of F (n_rows, n); v : (n_rows, k) float64;
    out : (n, k) float64, accumulated in row order, then entry order (no fastmath: each
    column's sums are the same whatever the other columns are).
    """
    k = v.shape[1]
    for j in range(lo, hi):
        for p in range(indptr[j], indptr[j + 1]):
            i = indices[p]
            f = data[p]
            for c in range(k):
                out[i, c] += f * v[j, c]


@njit(nogil=True, cache=True)
def add_entries_to_rows(per_row, cols, values, row, col, weight, n):
    """Add (row, col, weight) entries into a block of CSR rows, as new CSR rows.

    per_row : (k,) entries of each row; cols : (e,) int32; values : (e,) float64 (a row's
    entries contiguous, in row order); row, col, weight : (m,) entries to add, grouped by
    row (any order within a row), weight > 0. Each row keeps its own columns in their
    order, then the new columns in order of first appearance; duplicates are summed in the
    order given. Every row's result depends on that row's entries only.
    returns (per_row (k,), cols (e',) int32, values (e',) float64)
    """
    k = per_row.shape[0]
    slot = np.full(n, -1, np.int64)
    out_per_row = np.zeros(k, np.int64)
    out_cols = np.empty(cols.shape[0] + row.shape[0], np.int32)
    out_values = np.empty(cols.shape[0] + row.shape[0], np.float64)
    pos = 0
    src = 0
    q = 0
    for r in range(k):
        start = pos
        for e in range(src, src + per_row[r]):
            slot[cols[e]] = pos
            out_cols[pos] = cols[e]
            out_values[pos] = values[e]
            pos += 1
        src += per_row[r]
        while q < row.shape[0] and row[q] == r:
            c = col[q]
            if slot[c] >= 0:
                out_values[slot[c]] += weight[q]
            else:
                slot[c] = pos
                out_cols[pos] = c
                out_values[pos] = weight[q]
                pos += 1
            q += 1
        for e in range(start, pos):
            slot[out_cols[e]] = -1
        out_per_row[r] = pos - start
    return out_per_row, out_cols[:pos].copy(), out_values[:pos].copy()


# ------------------------------------------------------------------ hierarchical radiosity
# The links of ``engine.hierarchical``: per candidate pair a few hundred flops (corners,
# plane tests, a contour integral from four points, a point-to-point kernel, a shaft
# test) that numpy spreads over a dozen passes of (k, 4, 4) temporaries. These kernels do
# each pair in one pass with the same expressions (tests/engine/hierarchical/
# test_link_kernels.py checks them against the numpy functions they replace).

MIDPOINT_ST = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])
"""engine.hierarchical.elements.MIDPOINTS, repeated here so the kernels see a constant."""
CORNER_ST = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
"""The corners a, a+u, a+u+v, a+v of an element (``Forest.polygons_m``)."""


@njit(nogil=True, cache=True)
def _lambert_sum(px, py, pz, nx, ny, nz, v, m):
    """Lambert's contour sum (``engine.contour._lambert``) for the first m vertices of
    v (≥ m, 3), a polygon wholly in front of the receiver at p with normal n [-]."""
    tot = 0.0
    for e in range(m):
        f = e + 1 if e + 1 < m else 0
        rx, ry, rz = v[e, 0] - px, v[e, 1] - py, v[e, 2] - pz
        bx, by, bz = v[f, 0] - px, v[f, 1] - py, v[f, 2] - pz
        cx = ry * bz - rz * by
        cy = rz * bx - rx * bz
        cz = rx * by - ry * bx
        cn = np.sqrt(cx * cx + cy * cy + cz * cz)
        if cn > 1e-300:
            gamma = np.arctan2(cn, rx * bx + ry * by + rz * bz)
            tot += gamma * (cx * nx + cy * ny + cz * nz) / cn
    return -tot / (2 * np.pi)


@njit(nogil=True, cache=True)
def point_polygon_form_factor(px, py, pz, nx, ny, nz, poly, clip):
    """Exact unoccluded form factor [-] from a differential receiver at p (unit normal n)
    to the convex polygon ``poly`` (k, 3) [m], front face only, clipped to the receiver's
    tangent plane (``engine.contour.contour_form_factor`` for one pair, same formulas);
    ``clip`` (k + 1, 3) is scratch."""
    k = poly.shape[0]
    e1x, e1y, e1z = poly[1, 0] - poly[0, 0], poly[1, 1] - poly[0, 1], poly[1, 2] - poly[0, 2]
    e2x, e2y, e2z = poly[2, 0] - poly[0, 0], poly[2, 1] - poly[0, 1], poly[2, 2] - poly[0, 2]
    pnx = e1y * e2z - e1z * e2y
    pny = e1z * e2x - e1x * e2z
    pnz = e1x * e2y - e1y * e2x
    if -(pnx * (poly[0, 0] - px) + pny * (poly[0, 1] - py) + pnz * (poly[0, 2] - pz)) <= 0:
        return 0.0
    all_front = True
    any_ahead = False
    for q in range(k):
        sd = (poly[q, 0] - px) * nx + (poly[q, 1] - py) * ny + (poly[q, 2] - pz) * nz
        if sd < 0:
            all_front = False
        if sd > 0:
            any_ahead = True
    if all_front:
        f = _lambert_sum(px, py, pz, nx, ny, nz, poly, k)
    elif not any_ahead:
        return 0.0
    else:  # Sutherland–Hodgman against the tangent plane (contour.clip_polygons)
        m = 0
        for e in range(k):
            g = e + 1 if e + 1 < k else 0
            se = (poly[e, 0] - px) * nx + (poly[e, 1] - py) * ny + (poly[e, 2] - pz) * nz
            sg = (poly[g, 0] - px) * nx + (poly[g, 1] - py) * ny + (poly[g, 2] - pz) * nz
            if se >= 0 and m <= k:
                clip[m, 0], clip[m, 1], clip[m, 2] = poly[e, 0], poly[e, 1], poly[e, 2]
                m += 1
            if (se >= 0) != (sg >= 0) and m <= k:
                t = se / (se - sg)
                for x in range(3):
                    clip[m, x] = poly[e, x] + t * (poly[g, x] - poly[e, x])
                m += 1
        if m < 3:
            return 0.0
        f = _lambert_sum(px, py, pz, nx, ny, nz, clip, m)
    return min(max(f, 0.0), 1.0)


@njit(nogil=True, cache=True)
def _element_polygon(e, origin, edge_u, edge_v, out):
    """Fill out (4, 3) with element e's corners (``Forest.polygons_m``) [m]."""
    for q in range(4):
        s, t = CORNER_ST[q, 0], CORNER_ST[q, 1]
        for x in range(3):
            out[q, x] = origin[e, x] + s * edge_u[e, x] + t * edge_v[e, x]


@njit(nogil=True, cache=True)
def element_link_form_factors(r, s, origin, edge_u, edge_v, normal, offset_m, tol_m):
    """For candidate links (r, s) (k,) between quadtree elements: whether they face each
    other (``hierarchical.links.facing``: some corner of each more than ``tol_m`` in front
    of the other's plane) and, where they do, F̂_rs = ¼ Σ_q F(dA_q → s) over r's four
    midpoints lifted ``offset_m`` off it (``links.unoccluded_form_factors``), else 0.

    origin, edge_u, edge_v, normal : (e, 3) float64 of the forest [m]
    returns (facing (k,) bool, F̂ (k,) float64 [-], wholly (k,) bool: every corner of
    each more than ``tol_m`` in front of the other's plane)
    """
    k = r.shape[0]
    facing = np.zeros(k, np.bool_)
    wholly = np.zeros(k, np.bool_)
    ff = np.zeros(k)
    pr = np.empty((4, 3))
    ps = np.empty((4, 3))
    clip = np.empty((5, 3))
    for i in range(k):
        a, b = r[i], s[i]
        _element_polygon(a, origin, edge_u, edge_v, pr)
        _element_polygon(b, origin, edge_u, edge_v, ps)
        s_ahead = -np.inf
        r_ahead = -np.inf
        s_least = np.inf
        r_least = np.inf
        for q in range(4):
            ds = 0.0
            dr = 0.0
            for x in range(3):
                ds += (ps[q, x] - origin[a, x]) * normal[a, x]
                dr += (pr[q, x] - origin[b, x]) * normal[b, x]
            s_ahead = max(s_ahead, ds)
            r_ahead = max(r_ahead, dr)
            s_least = min(s_least, ds)
            r_least = min(r_least, dr)
        if not (s_ahead > tol_m and r_ahead > tol_m):
            continue
        facing[i] = True
        wholly[i] = s_least > tol_m and r_least > tol_m
        nx, ny, nz = normal[a, 0], normal[a, 1], normal[a, 2]
        acc = 0.0
        for q in range(4):
            u, v = MIDPOINT_ST[q, 0], MIDPOINT_ST[q, 1]
            px = origin[a, 0] + u * edge_u[a, 0] + v * edge_v[a, 0] + offset_m * nx
            py = origin[a, 1] + u * edge_u[a, 1] + v * edge_v[a, 1] + offset_m * ny
            pz = origin[a, 2] + u * edge_u[a, 2] + v * edge_v[a, 2] + offset_m * nz
            acc += point_polygon_form_factor(px, py, pz, nx, ny, nz, ps, clip)
        ff[i] = acc / 4
    return facing, ff, wholly


@njit(nogil=True, cache=True)
def point_element_form_factors(points, normals, s, origin, edge_u, edge_v, normal, tol_m):
    """For sensor links from points (k, 3) [m] facing unit ``normals`` (k, 3) to elements
    s (k,): whether they may see each other (``hierarchical.sensors._in_front``: some
    corner of s more than ``tol_m`` in front of the point's tangent plane and the point
    more than ``tol_m`` in front of s's plane) and, where so, the exact unoccluded
    F̂(p → s) (``sensors._unoccluded``), else 0.

    returns (facing (k,) bool, F̂ (k,) float64 [-])
    """
    k = s.shape[0]
    facing = np.zeros(k, np.bool_)
    ff = np.zeros(k)
    ps = np.empty((4, 3))
    clip = np.empty((5, 3))
    for i in range(k):
        b = s[i]
        _element_polygon(b, origin, edge_u, edge_v, ps)
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        ahead = -np.inf
        for q in range(4):
            ahead = max(ahead, (ps[q, 0] - px) * nx + (ps[q, 1] - py) * ny + (ps[q, 2] - pz) * nz)
        p_ahead = (
            (px - origin[b, 0]) * normal[b, 0]
            + (py - origin[b, 1]) * normal[b, 1]
            + (pz - origin[b, 2]) * normal[b, 2]
        )
        if not (ahead > tol_m and p_ahead > tol_m):
            continue
        facing[i] = True
        ff[i] = point_polygon_form_factor(px, py, pz, nx, ny, nz, ps, clip)
    return facing, ff


@njit(nogil=True, cache=True)
def cluster_pair_terms(r, s, lo, hi, centroid, normal, radius, quad_m, quad_w, area, tol_m, separation):
    """For candidate node pairs (r, s) (k,) of ``hierarchical.clusters``: whether they may
    see each other and whether each lies wholly in front of the other's plane
    (``clusters.nodes_facing``), and for pairs wholly in front and well separated
    (|c_r − c_s| > separation × (r_r + r_s)) the kernel estimate F̂_rs
    (``clusters.kernel_form_factors``), else 0.

    lo, hi, centroid, normal : (n+c, 3) [m]; radius, area : (n+c,); quad_m (n+c, 4, 3) [m];
    quad_w (n+c, 4) [-]
    returns (facing (k,) bool, separated (k,) bool: wholly in front and well separated,
    F̂ (k,) float64 [-])
    """
    k = r.shape[0]
    facing = np.zeros(k, np.bool_)
    separated = np.zeros(k, np.bool_)
    ff = np.zeros(k)
    for i in range(k):
        a, b = r[i], s[i]
        # plane_extent(b's box, a's plane) and (a's box, b's plane)
        cb = 0.0
        hb = 0.0
        ca = 0.0
        ha = 0.0
        for x in range(3):
            cb += (0.5 * (lo[b, x] + hi[b, x]) - centroid[a, x]) * normal[a, x]
            hb += 0.5 * (hi[b, x] - lo[b, x]) * abs(normal[a, x])
            ca += (0.5 * (lo[a, x] + hi[a, x]) - centroid[b, x]) * normal[b, x]
            ha += 0.5 * (hi[a, x] - lo[a, x]) * abs(normal[b, x])
        if not (cb + hb > tol_m and ca + ha > tol_m):
            continue
        facing[i] = True
        if not (cb - hb > tol_m and ca - ha > tol_m):
            continue
        d2c = 0.0
        for x in range(3):
            d2c += (centroid[a, x] - centroid[b, x]) ** 2
        if not (np.sqrt(d2c) > separation * (radius[a] + radius[b])):
            continue
        separated[i] = True
        acc = 0.0
        for p in range(4):
            for q in range(4):
                dx = quad_m[b, q, 0] - quad_m[a, p, 0]
                dy = quad_m[b, q, 1] - quad_m[a, p, 1]
                dz = quad_m[b, q, 2] - quad_m[a, p, 2]
                d2 = dx * dx + dy * dy + dz * dz
                cos_r = max(dx * normal[a, 0] + dy * normal[a, 1] + dz * normal[a, 2], 0.0)
                cos_s = max(-(dx * normal[b, 0] + dy * normal[b, 1] + dz * normal[b, 2]), 0.0)
                if d2 > 0:
                    acc += (area[b] * (quad_w[a, p] * quad_w[b, q])) * (cos_r * cos_s / (np.pi * d2 * d2))
        ff[i] = acc
    return facing, separated, ff


@njit(nogil=True, cache=True)
def shaft_clear_boxes(lo_a, hi_a, lo_b, hi_b, own_a, own_b, occ_lo, occ_hi, tol_m):
    """(k,) whether no occluder box but the pair's own two (``own_a``, ``own_b`` (k,)
    surface indices) meets the shaft between boxes (lo_a, hi_a) and (lo_b, hi_b) (k, 3)
    [m]: ``hierarchical.clusters.shaft_clear``'s separating-axis test (the boxes' common
    bounding box, then the three cross axes of the centre line), pair by pair, stopping at
    the first occluder that meets it.

    occ_lo, occ_hi : (m, 3) occluder boxes [m]
    """
    k = lo_a.shape[0]
    m = occ_lo.shape[0]
    out = np.ones(k, np.bool_)
    axes = np.empty((3, 3))
    ca = np.empty(3)
    ra = np.empty(3)
    cb = np.empty(3)
    rb = np.empty(3)
    for i in range(k):
        have_axes = False
        for j in range(m):
            if j == own_a[i] or j == own_b[i]:
                continue
            meets = True
            for x in range(3):
                lo = min(lo_a[i, x], lo_b[i, x])
                hi = max(hi_a[i, x], hi_b[i, x])
                if not (occ_lo[j, x] < hi - tol_m and occ_hi[j, x] > lo + tol_m):
                    meets = False
                    break
            if not meets:
                continue
            if not have_axes:  # cross products of the centre line with the coordinate axes
                d0 = 0.5 * (lo_b[i, 0] + hi_b[i, 0]) - 0.5 * (lo_a[i, 0] + hi_a[i, 0])
                d1 = 0.5 * (lo_b[i, 1] + hi_b[i, 1]) - 0.5 * (lo_a[i, 1] + hi_a[i, 1])
                d2 = 0.5 * (lo_b[i, 2] + hi_b[i, 2]) - 0.5 * (lo_a[i, 2] + hi_a[i, 2])
                dn = max(np.sqrt(d0 * d0 + d1 * d1 + d2 * d2), 1e-300)
                d0, d1, d2 = d0 / dn, d1 / dn, d2 / dn
                axes[0, 0], axes[0, 1], axes[0, 2] = 0.0, d2, -d1
                axes[1, 0], axes[1, 1], axes[1, 2] = -d2, 0.0, d0
                axes[2, 0], axes[2, 1], axes[2, 2] = d1, -d0, 0.0
                for q in range(3):
                    ca[q] = 0.0
                    ra[q] = 0.0
                    cb[q] = 0.0
                    rb[q] = 0.0
                    for x in range(3):
                        ca[q] += axes[q, x] * 0.5 * (lo_a[i, x] + hi_a[i, x])
                        ra[q] += abs(axes[q, x]) * 0.5 * (hi_a[i, x] - lo_a[i, x])
                        cb[q] += axes[q, x] * 0.5 * (lo_b[i, x] + hi_b[i, x])
                        rb[q] += abs(axes[q, x]) * 0.5 * (hi_b[i, x] - lo_b[i, x])
                have_axes = True
            apart = False
            for q in range(3):
                co = 0.0
                ro = 0.0
                for x in range(3):
                    co += axes[q, x] * 0.5 * (occ_lo[j, x] + occ_hi[j, x])
                    ro += abs(axes[q, x]) * 0.5 * (occ_hi[j, x] - occ_lo[j, x])
                scale = tol_m * np.sqrt(axes[q, 0] ** 2 + axes[q, 1] ** 2 + axes[q, 2] ** 2)
                h_lo = min(ca[q] - ra[q], cb[q] - rb[q])
                h_hi = max(ca[q] + ra[q], cb[q] + rb[q])
                if co + ro < h_lo + scale or co - ro > h_hi - scale:
                    apart = True
                    break
            if not apart:
                out[i] = False
                break
    return out
