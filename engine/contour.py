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


def contour_form_factor(points_m: np.ndarray, normals: np.ndarray, polygons_m: np.ndarray) -> np.ndarray:
    """Exact, unoccluded form factor from differential receivers to polygons.

    points_m : (..., 3) receiver positions [m];  normals : (..., 3) unit receiver normals
    polygons_m : (..., k, 3) convex planar polygons [m], broadcast against the points.
    Only the polygon's front face (right-hand rule) counts: a receiver behind the
    polygon's plane gets 0.

    returns (...,) form factor [-], in [0, 1]
    """
    p = np.asarray(points_m, dtype=float)[..., None, :]
    n = np.asarray(normals, dtype=float)
    poly = np.asarray(polygons_m, dtype=float)
    shape = np.broadcast_shapes(p.shape, poly.shape)
    poly = np.broadcast_to(poly, shape)
    p = np.broadcast_to(p, shape)
    n = np.broadcast_to(n, (*shape[:-2], 3))
    # front face of the polygon must face the receiver
    e1 = poly[..., 1, :] - poly[..., 0, :]
    e2 = poly[..., 2, :] - poly[..., 0, :]
    pn = np.cross(e1, e2)
    facing = np.einsum("...i,...i->...", pn, p[..., 0, :] - poly[..., 0, :]) > 0
    signed = np.einsum("...ki,...i->...k", poly - p, n)
    clipped, count = clip_polygons(poly, signed)
    r = clipped - p[..., :1, :].repeat(clipped.shape[-2], axis=-2)
    rb = np.roll(r, -1, axis=-2)
    c = np.cross(r, rb)
    cn = np.linalg.norm(c, axis=-1)
    dot = np.einsum("...i,...i->...", r, rb)
    gamma = np.arctan2(cn, dot)
    with np.errstate(invalid="ignore", divide="ignore"):
        term = np.where(cn > 1e-300, gamma * np.einsum("...ki,...i->...k", c, n) / cn, 0.0)
    f = -term.sum(axis=-1) / (2 * np.pi)
    return np.where(facing & (count >= 3), np.clip(f, 0.0, 1.0), 0.0)
