"""Form factors F_ij: the fraction of flux leaving patch i that arrives at patch j.

Two methods, selectable in settings:

- ``hemisphere`` (default): from each patch, rays start at stratified points on the
  patch in cosine-weighted directions (scrambled Sobol', seeded); F_ij is the fraction
  of patch i's rays whose first hit is patch j. Occlusion comes for free, F is sparse
  (CSR), and rays that leave the scene or hit the black back of a one-sided surface are
  counted separately.
- ``exact``: Lambert's contour integral from quadrature points on patch i to each patch
  j, times the fraction of shadow rays from those points to j's centroid that arrive.
  O(n²): for small scenes and for cross-checking the rays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .contour import contour_form_factor
from .errors import ResourceLimitError
from .patches import PatchSet
from .rays import RayTracer, ray_offset_m
from .sampling import cosine_directions, rotated_samples, sobol_points, triangle_points

# Dunavant's degree-2 rule: barycentric points and weights (Dunavant 1985, IJNME 21).
TRI_RULE_2 = (
    np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]]),
    np.full(3, 1 / 3),
)
# Dunavant's degree-4 six-point rule.
_A, _B = 0.445948490915965, 0.091576213509771
TRI_RULE_4 = (
    np.array(
        [
            [1 - 2 * _A, _A, _A],
            [_A, 1 - 2 * _A, _A],
            [_A, _A, 1 - 2 * _A],
            [1 - 2 * _B, _B, _B],
            [_B, 1 - 2 * _B, _B],
            [_B, _B, 1 - 2 * _B],
        ]
    ),
    np.array([0.223381589678011] * 3 + [0.109951743655322] * 3),
)

EXACT_MAX_PATCHES = 6000


@dataclass(frozen=True)
class FormFactors:
    """Form factors of a patch set.

    matrix : (n, n) CSR, F_ij [-]
    escape_fraction : (n,) fraction of each patch's rays that left the scene
    backface_fraction : (n,) fraction that hit the back of a one-sided surface
    rays : rays cast to estimate them
    method : "hemisphere" | "exact"
    """

    matrix: sp.csr_matrix
    escape_fraction: np.ndarray
    backface_fraction: np.ndarray
    rays: int
    method: str

    def arrival_operator(self, area_m2: np.ndarray) -> sp.csr_matrix:
        """K with K_ij = A_j F_ji / A_i: irradiance on i per unit exitance of j [lx per lm/m²].

        By reciprocity K equals F; built from the shooting side, it conserves each
        patch's flux exactly (Σ_i A_i K_ij = A_j Σ_i F_ji), whatever the ray noise.
        """
        a = np.asarray(area_m2, dtype=float)
        return (sp.diags(1.0 / a) @ self.matrix.T @ sp.diags(a)).tocsr()


def classify_hits(patches: PatchSet, triangle: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Patch seen by each ray: >= 0 a patch, -1 a miss (escaped), -2 a black back face.

    triangle : (m,) hit triangle or -1;  directions : (m, 3)
    """
    out = np.full(len(triangle), -1, dtype=np.int64)
    hit = triangle >= 0
    t = triangle[hit]
    front_normal = patches.normal[patches.triangle_front_patch[t]]
    from_front = np.einsum("ij,ij->i", directions[hit], front_normal) < 0
    seen = np.where(from_front, patches.triangle_front_patch[t], patches.triangle_back_patch[t])
    out[hit] = np.where(seen >= 0, seen, -2)
    return out


def parallelogram_patches(patches: PatchSet) -> tuple[np.ndarray, np.ndarray]:
    """Patches that are parallelograms made of two triangles (a, b, c) + (a, c, d).

    returns (mask (n,) bool, corners (n, 3, 3): a, b, d, meaningful where mask)
    """
    ptr = patches.patch_triangle_ptr
    two = np.diff(ptr) == 2
    first = patches.patch_triangles[np.minimum(ptr[:-1], len(patches.patch_triangles) - 1)]
    second = patches.patch_triangles[np.minimum(ptr[:-1] + 1, len(patches.patch_triangles) - 1)]
    t0 = patches.triangles[first]
    t1 = patches.triangles[second]
    v = patches.vertices_m
    shared = (t0[:, 0] == t1[:, 0]) & (t0[:, 2] == t1[:, 1])
    a, b, c, d = v[t0[:, 0]], v[t0[:, 1]], v[t0[:, 2]], v[t1[:, 2]]
    scale = np.linalg.norm(c - a, axis=1) + 1e-300
    flat = np.linalg.norm(a + c - b - d, axis=1) < 1e-9 * scale
    return two & shared & flat, np.stack([a, b, d], axis=1)


def sample_patch_points(patches: PatchSet, patch_index: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Uniform points on patches (which may hold several triangles).

    Parallelogram patches (the common case) are sampled by the bilinear map, which keeps
    the low-discrepancy points stratified over the patch; others pick a triangle in
    proportion to its area, then a point by the square-root map.

    patch_index : (k,) patches;  u : (k, r, 3) in [0, 1) (triangle choice, position)
    returns (k, r, 3) points [m]
    """
    ptr = patches.patch_triangle_ptr
    tri_area = patches.triangle_area_m2[patches.patch_triangles]
    owner = np.repeat(np.arange(patches.n_patches), np.diff(ptr))
    cum = np.cumsum(tri_area)
    start = np.concatenate([[0.0], cum])[ptr[:-1]]
    frac = (cum - start[owner]) / patches.area_m2[owner]
    keys = owner + np.minimum(frac, 1.0)
    keys[ptr[1:] - 1] = np.arange(patches.n_patches) + 1.0  # exact upper end of each patch
    entry = np.searchsorted(keys, patch_index[:, None] + u[..., 0], side="right")
    entry = np.minimum(entry, ptr[patch_index + 1][:, None] - 1)
    tri = patches.triangles[patches.patch_triangles[entry]]
    v = patches.vertices_m
    pts = triangle_points(u[..., 1:3], v[tri[..., 0]], v[tri[..., 1]], v[tri[..., 2]])
    quad, corners = parallelogram_patches(patches)
    q = quad[patch_index]
    if q.any():
        c = corners[patch_index[q]]
        uq = u[q]
        pts[q] = (
            c[:, None, 0]
            + uq[..., 1:2] * (c[:, None, 1] - c[:, None, 0])
            + uq[..., 2:3] * (c[:, None, 2] - c[:, None, 0])
        )
    return pts


def hemisphere_form_factors(
    patches: PatchSet,
    tracer: RayTracer,
    rays_per_patch: int,
    seed: int,
    chunk_patches: int | None = None,
    progress=None,
) -> FormFactors:
    """Estimate F by cosine-weighted hemisphere rays from every patch (see module doc)."""
    n = patches.n_patches
    r = int(rays_per_patch)
    base = sobol_points(r, 5, seed)
    shifts = np.random.default_rng([seed, 1]).random((n, 5))
    offset = ray_offset_m(patches.diagonal_m)
    chunk = chunk_patches or max(1, (1 << 20) // r)
    rows, cols, counts = [], [], []
    escape = np.zeros(n)
    back = np.zeros(n)
    for a in range(0, n, chunk):
        idx = np.arange(a, min(a + chunk, n))
        u = rotated_samples(base, shifts[idx])
        pts = sample_patch_points(patches, idx, u[..., :3])
        nrm = patches.normal[idx]
        dirs = cosine_directions(u[..., 3:5], nrm)
        origins = pts + offset * nrm[:, None, :]
        tri, _ = tracer.intersect(origins.reshape(-1, 3), dirs.reshape(-1, 3))
        seen = classify_hits(patches, tri, dirs.reshape(-1, 3)).reshape(len(idx), r)
        escape[idx] = (seen == -1).sum(axis=1) / r
        back[idx] = (seen == -2).sum(axis=1) / r
        row = np.broadcast_to(idx[:, None], seen.shape)
        ok = seen >= 0
        key = row[ok] * n + seen[ok]
        uk, cnt = np.unique(key, return_counts=True)
        rows.append(uk // n)
        cols.append(uk % n)
        counts.append(cnt)
        if progress:
            progress("form factors", min(1.0, (a + len(idx)) / n))
    data = np.concatenate(counts) / r
    f = sp.csr_matrix((data, (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return FormFactors(f, escape, back, n * r, "hemisphere")


def patch_quadrature(patches: PatchSet, rule=TRI_RULE_2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature points over every patch.

    returns (points_m (q, 3), weights (q,) summing to 1 per patch, patch (q,))
    """
    bary, w = rule
    tri_idx = patches.patch_triangles
    owner = np.repeat(np.arange(patches.n_patches), np.diff(patches.patch_triangle_ptr))
    v = patches.vertices_m[patches.triangles[tri_idx]]  # (m, 3, 3)
    pts = np.einsum("qk,mkd->mqd", bary, v).reshape(-1, 3)
    frac = patches.triangle_area_m2[tri_idx] / patches.area_m2[owner]
    weights = (frac[:, None] * w[None, :]).ravel()
    return pts, weights, np.repeat(owner, len(w))


def exact_form_factors(
    patches: PatchSet, tracer: RayTracer, rule=TRI_RULE_4, occlusion: bool = True, progress=None
) -> FormFactors:
    """F by the contour integral from quadrature points, with shadow-ray visibility."""
    n = patches.n_patches
    if n > EXACT_MAX_PATCHES:
        raise ResourceLimitError(
            f"exact form factors are O(n²): {n} patches > {EXACT_MAX_PATCHES}; use 'hemisphere'",
            limit="exact_form_factor_patches",
            requested=n,
            allowed=EXACT_MAX_PATCHES,
        )
    pts, w, owner = patch_quadrature(patches, rule)
    offset = ray_offset_m(patches.diagonal_m)
    tri_pts = patches.vertices_m[patches.triangles]  # (t, 3, 3)
    tri_patch = patches.triangle_front_patch
    # each triangle appears once per side it carries a patch on
    tri_list = [(np.arange(len(tri_pts)), tri_pts, tri_patch)]
    two = patches.triangle_back_patch >= 0
    if two.any():
        tri_list.append((np.flatnonzero(two), tri_pts[two][:, ::-1], patches.triangle_back_patch[two]))
    f = np.zeros((n, n))
    nrm = patches.normal[owner]
    rays = 0
    block = max(1, 4_000_000 // max(1, len(tri_pts)))
    for a in range(0, len(pts), block):
        sl = slice(a, a + block)
        p, nq, wq, oq = pts[sl], nrm[sl], w[sl], owner[sl]
        origin = p + offset * nq
        for _, polys, tp in tri_list:
            ff = contour_form_factor(origin[:, None, :], nq[:, None, :], polys[None, :, :, :])
            if occlusion:
                qi, ti = np.nonzero(ff > 0)
                target = polys[ti].mean(axis=1)
                blocked = tracer.occluded(
                    origin[qi], target - 1e-6 * patches.diagonal_m * (target - origin[qi])
                )
                rays += len(qi)
                ff[qi[blocked], ti[blocked]] = 0.0
            # sum quadrature points into their patch's row, triangles into their patch's column
            rows = sp.csr_matrix((wq, (oq, np.arange(len(oq)))), shape=(n, len(oq)))
            cols = sp.csr_matrix((np.ones(len(tp)), (np.arange(len(tp)), tp)), shape=(len(tp), n))
            f += (rows @ sp.csr_matrix(ff) @ cols).toarray()
        if progress:
            progress("form factors", min(1.0, (a + block) / len(pts)))
    np.fill_diagonal(f, 0.0)
    total = f.sum(axis=1)
    return FormFactors(sp.csr_matrix(f), np.clip(1 - total, 0, 1), np.zeros(n), rays, "exact")
