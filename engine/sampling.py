"""Seeded low-discrepancy samples: points on triangles, cosine-weighted directions.

One scrambled Sobol' sequence (Owen scrambling, seeded) gives the base point set; each
patch or sensor gets its own Cranley–Patterson rotation (a seeded uniform shift mod 1), so
samples are stratified within a patch and decorrelated between patches.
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


def rotated_samples(base: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    """Cranley–Patterson rotation: (n, dim) base and (k, dim) shifts -> (k, n, dim)."""
    return np.mod(base[None, :, :] + shifts[:, None, :], 1.0)


def cosine_directions(u: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Cosine-weighted hemisphere directions about each normal (pdf = cos θ / π).

    u : (k, n, 2) in [0, 1);  normals : (k, 3) unit
    returns (k, n, 3) unit directions
    """
    r = np.sqrt(u[..., 0])
    phi = 2 * np.pi * u[..., 1]
    x, y = r * np.cos(phi), r * np.sin(phi)
    z = np.sqrt(np.clip(1 - u[..., 0], 0, 1))
    t1, t2 = orthonormal_basis(normals)
    return x[..., None] * t1[:, None, :] + y[..., None] * t2[:, None, :] + z[..., None] * normals[:, None, :]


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
