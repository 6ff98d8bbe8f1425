"""Exact point-to-polygon form factors by Lambert's contour integral.

For a differential receiver at p with unit normal n and a planar polygon with vertices
V_0..V_{m-1}, the form factor (fraction of the receiver's cosine-weighted hemisphere the
polygon covers, i.e. projected solid angle / π) is

    F = 1/(2π) Σ_k  γ_k · n · (R_k × R_{k+1}) / |R_k × R_{k+1}|,   R_k = V_k − p,

with γ_k the angle between R_k and R_{k+1}, for a polygon wound clockwise as seen from p
(its right-hand-rule normal points towards p). The formula holds only for the part of
the polygon in front of the receiver's tangent plane, so polygons are first clipped to
that half-space (Sutherland–Hodgman, vectorised). Reference: Siegel & Howell, *Thermal
Radiation Heat Transfer*, ch. 4 (contour integration); Baum, Rushmeier & Winget (1989).
"""

from __future__ import annotations

import numpy as np


def clip_polygons(vertices_m: np.ndarray, signed_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clip polygons to the half-space where ``signed_m >= 0``.

    vertices_m : (..., k, 3) polygon vertices;  signed_m : (..., k) signed distances
    returns (..., k + 1, 3) vertices, padded by repeating the last kept vertex, and
    (...,) the number of vertices kept (0 when the polygon is wholly clipped).
    """
    v = vertices_m
    s = signed_m
    k = v.shape[-2]
    vb = np.roll(v, -1, axis=-2)
    sb = np.roll(s, -1, axis=-1)
    inside = s >= 0
    cross = inside != (sb >= 0)
    denom = np.where(cross, s - sb, 1.0)
    t = np.where(cross, s / denom, 0.0)
    x = v + t[..., None] * (vb - v)
    # slot 2e holds vertex e (if inside), slot 2e+1 the crossing on edge e (if any)
    cand = np.stack([v, x], axis=-2).reshape(*v.shape[:-2], 2 * k, 3)
    valid = np.stack([inside, cross], axis=-1).reshape(*s.shape[:-1], 2 * k)
    order = np.argsort(~valid, axis=-1, kind="stable")
    cand = np.take_along_axis(cand, order[..., None], axis=-2)
    count = valid.sum(axis=-1)
    out = cand[..., : k + 1, :]
    last = np.take_along_axis(cand, np.maximum(count - 1, 0)[..., None, None], axis=-2)
    pad = np.arange(k + 1) >= count[..., None]
    out = np.where(pad[..., None], last, out)
    return out, np.minimum(count, k + 1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than np.cross for large stacks)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def _unclipped(p: np.ndarray, n: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Lambert's sum for (N, k, 3) polygons wholly in front of receivers p (N, 3), n (N, 3)."""
    r = poly - p[:, None, :]
    rb = np.roll(r, -1, axis=1)
    c = _cross(r, rb)
    cn = np.sqrt(np.einsum("nki,nki->nk", c, c))
    dot = np.einsum("nki,nki->nk", r, rb)
    gamma = np.arctan2(cn, dot)
    cdotn = np.einsum("nki,ni->nk", c, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        term = np.where(cn > 1e-300, gamma * cdotn / cn, 0.0)
    return -term.sum(axis=1) / (2 * np.pi)


def contour_form_factor(points_m: np.ndarray, normals: np.ndarray, polygons_m: np.ndarray) -> np.ndarray:
    """Exact, unoccluded form factor from differential receivers to polygons.

    points_m : (..., 3) receiver positions [m];  normals : (..., 3) unit receiver normals
    polygons_m : (..., k, 3) convex planar polygons [m], broadcast against the points.
    Only the polygon's front face (right-hand rule) counts: a receiver behind the
    polygon's plane gets 0. Polygons crossing the receiver's tangent plane are clipped.

    returns (...,) form factor [-], in [0, 1]
    """
    p = np.asarray(points_m, dtype=float)
    n = np.asarray(normals, dtype=float)
    poly = np.asarray(polygons_m, dtype=float)
    k = poly.shape[-2]
    shape = np.broadcast_shapes(p.shape[:-1], n.shape[:-1], poly.shape[:-2])
    p = np.broadcast_to(p, (*shape, 3)).reshape(-1, 3)
    n = np.broadcast_to(n, (*shape, 3)).reshape(-1, 3)
    poly = np.broadcast_to(poly, (*shape, k, 3)).reshape(-1, k, 3)
    out = np.zeros(len(p))
    pn = _cross(poly[:, 1] - poly[:, 0], poly[:, 2] - poly[:, 0])
    facing = np.einsum("ni,ni->n", pn, p - poly[:, 0]) > 0
    signed = np.einsum("nki,ni->nk", poly - p[:, None, :], n)
    front = facing & np.all(signed >= 0, axis=1)
    cut = facing & ~front & np.any(signed > 0, axis=1)
    if front.any():
        out[front] = _unclipped(p[front], n[front], poly[front])
    if cut.any():
        clipped, count = clip_polygons(poly[cut], signed[cut])
        f = _unclipped(p[cut], n[cut], clipped)
        out[cut] = np.where(count >= 3, f, 0.0)
    return np.clip(out, 0.0, 1.0).reshape(shape)
