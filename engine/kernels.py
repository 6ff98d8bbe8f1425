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
