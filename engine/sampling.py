"""Seeded low-discrepancy samples: points on triangles, cosine-weighted directions.

One scrambled Sobol' sequence (scipy's LMS + digital-shift scrambling, seeded) gives the
base point set; each patch or sensor gets its own Cranley–Patterson rotation (a seeded
uniform shift mod 1), so samples are stratified within a patch and decorrelated between
patches.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

from .geometry import orthonormal_basis


def sobol_points(n: int, dim: int, seed: int) -> np.ndarray:
    """(n, dim) scrambled Sobol' points in [0, 1). n need not be a power of two."""
    m = max(0, int(np.ceil(np.log2(max(n, 1)))))
    s = qmc.Sobol(d=dim, scramble=True, seed=np.random.default_rng(seed))
    return s.random_base2(m)[:n]


def triangle_points(u: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Uniform points on triangles by the square-root map (area preserving).

    u : (..., 2) in [0, 1); a, b, c : (..., 3) vertices broadcastable to u's leading shape
    """
    s = np.sqrt(u[..., 0:1])
    return (1 - s) * a + s * (1 - u[..., 1:2]) * b + s * u[..., 1:2] * c


def uniform_sphere_directions(u: np.ndarray) -> np.ndarray:
    """(..., 2) in [0, 1) -> (..., 3) directions uniform over the sphere."""
    z = 1 - 2 * u[..., 0]
    r = np.sqrt(np.clip(1 - z * z, 0, 1))
    phi = 2 * np.pi * u[..., 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def hilbert_index(x: np.ndarray, y: np.ndarray, bits: int) -> np.ndarray:
    """Position (...,) int64 of integer cells (x, y) in [0, 2^bits)² along the Hilbert
    curve of that grid, which visits neighbouring cells one after the other."""
    x = np.asarray(x, dtype=np.int64).copy()
    y = np.asarray(y, dtype=np.int64).copy()
    d = np.zeros(np.broadcast(x, y).shape, dtype=np.int64)
    s = 1 << (bits - 1)
    while s > 0:
        rx = (x & s) > 0
        ry = (y & s) > 0
        d += s * s * ((3 * rx) ^ ry)
        # rotate the quadrant so that the sub-curve is traversed in standard orientation
        flip = ~ry & rx
        x = np.where(flip, s - 1 - x, x)
        y = np.where(flip, s - 1 - y, y)
        x, y = np.where(ry, x, y), np.where(ry, y, x)
        s >>= 1
    return d


def coherent_order(u: np.ndarray, v: np.ndarray, bits: int = 4) -> np.ndarray:
    """A permutation (n,) of the points (u, v) in [0, 1)² along a Hilbert curve over a
    2^bits × 2^bits grid (ties keep their order): consecutive points are close. For ray
    directions drawn from (u, v), consecutive rays go the same way and meet the same
    nodes of the tracer's tree while they are in cache."""
    g = 1 << bits
    cx = np.minimum((np.asarray(u) * g).astype(np.int64), g - 1)
    cy = np.minimum((np.asarray(v) * g).astype(np.int64), g - 1)
    return np.argsort(hilbert_index(cx, cy, bits), kind="stable")


class ShiftedSobol:
    """One scrambled Sobol' point set of ``n`` points in ``dim`` dimensions, with a seeded
    Cranley–Patterson shift per emitter; dimensions are served one at a time, contiguous.
    """

    def __init__(self, n: int, dim: int, emitters: int, seed: int, stream: int):
        self.base = np.ascontiguousarray(sobol_points(n, dim, seed).T, dtype=np.float32)  # (dim, n)
        self.shift = np.random.default_rng([seed, stream]).random((dim, emitters)).astype(np.float32)

    def dims(self, idx: np.ndarray, which: tuple[int, ...]) -> list[np.ndarray]:
        """For emitters ``idx`` (k,): a list of (k, n) float32 arrays in [0, 1)."""
        out = []
        for j in which:
            u = self.base[j][None, :] + self.shift[j][idx][:, None]
            u -= u >= 1
            out.append(u)
        return out


class Frames:
    """Tangent frames (t1, t2, n) of unit normals (m, 3), float32, for sampling rays."""

    def __init__(self, normals: np.ndarray):
        n = np.asarray(normals, dtype=float)
        t1, t2 = orthonormal_basis(n)
        self.t1, self.t2 = t1.astype(np.float32), t2.astype(np.float32)
        self.normal = n.astype(np.float32)

    def cosine_directions(self, idx: np.ndarray, u0: np.ndarray, u1: np.ndarray) -> np.ndarray:
        """Cosine-weighted directions (pdf cos θ / π) about the normals ``idx`` (k,).

        u0, u1 : (k, r) in [0, 1)  ->  (k, r, 3) float32
        """
        r = np.sqrt(u0)
        z = np.sqrt(np.maximum(1 - u0, 0))
        phi = np.float32(2 * np.pi) * u1
        x, y = r * np.cos(phi), r * np.sin(phi)
        out = np.empty((*u0.shape, 3), dtype=np.float32)
        for c in range(3):
            out[..., c] = (
                x * self.t1[idx, c, None] + y * self.t2[idx, c, None] + z * self.normal[idx, c, None]
            )
        return out
