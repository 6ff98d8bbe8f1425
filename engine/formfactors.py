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

import mmap
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .contour import contour_form_factor
from .errors import ResourceLimitError
from .kernels import add_entries_to_rows, count_hits_block, hemisphere_rays, sum_hits_block
from .patches import PatchSet
from .rays import RayTracer, ray_offset_m
from .sampling import Frames, ShiftedSobol, coherent_order, triangle_points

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
# At most this many matrix entries (3 GiB of address space, 12 B each) are reserved up
# front; only written pages are resident, but a larger reservation could be refused where
# the kernel limits overcommit. Past it, the arrays grow by doubling (a copy).
RESERVE_MAX_ENTRIES = 1 << 28


@dataclass(frozen=True)
class FormFactors:
    """Form factors of a patch set.

    matrix : (n, n) CSR, F_ij [-]
    escape_fraction : (n,) fraction of each patch's rays that left the scene
    backface_fraction : (n,) fraction absorbed by the black back of a one-sided surface
    rays : rays cast to estimate them
    method : "hemisphere" | "exact"
    transmitted : (n, n) CSR or None, T_ig: fraction of the flux leaving i that passes
        through glazed patch g (τ-weighted), for the energy balance

    With glazing, F_ij includes light reaching j through panes, weighted by each pane's τ
    at the ray's incidence (A_i F_ij = A_j F_ji still holds: τ depends only on the path).
    """

    matrix: sp.csr_matrix
    escape_fraction: np.ndarray
    backface_fraction: np.ndarray
    rays: int
    method: str
    transmitted: sp.csr_matrix | None = None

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


class PatchSampler:
    """Uniform points on patches (which may hold several triangles).

    Parallelogram patches (the common case) use the bilinear map, which keeps
    low-discrepancy points stratified over the patch; others pick a triangle in
    proportion to its area, then a point by the square-root map.
    """

    def __init__(self, patches: PatchSet):
        self.patches = patches
        self.quad, corners = parallelogram_patches(patches)
        self.origin = corners[:, 0].astype(np.float32)
        self.edge_u = (corners[:, 1] - corners[:, 0]).astype(np.float32)
        self.edge_v = (corners[:, 2] - corners[:, 0]).astype(np.float32)
        ptr = patches.patch_triangle_ptr
        owner = np.repeat(np.arange(patches.n_patches), np.diff(ptr))
        cum = np.cumsum(patches.triangle_area_m2[patches.patch_triangles])
        start = np.concatenate([[0.0], cum])[ptr[:-1]]
        keys = owner + np.minimum((cum - start[owner]) / patches.area_m2[owner], 1.0)
        keys[ptr[1:] - 1] = np.arange(patches.n_patches) + 1.0  # exact upper end of each patch
        self.keys = keys

    def points(self, patch_index: np.ndarray, u0: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
        """patch_index (k,); u0, u1, u2 (k, r) in [0, 1) -> (k, r, 3) float32 points [m].

        u0 picks the triangle (non-parallelogram patches only); u1, u2 place the point.
        """
        k, r = u1.shape
        pts = np.empty((k, r, 3), dtype=np.float32)
        for c in range(3):
            pts[..., c] = (
                self.origin[patch_index, c, None]
                + u1 * self.edge_u[patch_index, c, None]
                + u2 * self.edge_v[patch_index, c, None]
            )
        other = ~self.quad[patch_index]
        if other.any():
            ps = self.patches
            idx = patch_index[other]
            entry = np.searchsorted(self.keys, idx[:, None] + u0[other].astype(float), side="right")
            entry = np.minimum(entry, ps.patch_triangle_ptr[idx + 1][:, None] - 1)
            tri = ps.triangles[ps.patch_triangles[entry]]
            v = ps.vertices_m
            uv = np.stack([u1[other], u2[other]], axis=-1).astype(float)
            pts[other] = triangle_points(uv, v[tri[..., 0]], v[tri[..., 1]], v[tri[..., 2]])
        return pts


@dataclass(frozen=True)
class Hits:
    """What the rays of each emitter reached (fractions of its rays, weighted by τ after
    crossings).

    direct : (k, n) CSR, first hits on patches (``count_hits(merge_via=True)``: every hit)
    via : (k, n) CSR, hits after crossing glazing or a hole (τ-weighted), or None
    transmitted : (k, n) CSR, light passing through each glazed patch, or None
    escape, back : (k,) fraction that left the scene / was absorbed by black back faces
    """

    direct: sp.csr_matrix
    via: sp.csr_matrix | None
    transmitted: sp.csr_matrix | None
    escape: np.ndarray
    back: np.ndarray

    @property
    def total(self) -> sp.csr_matrix:
        return self.direct if self.via is None else (self.direct + self.via).tocsr()


def count_hits(
    patches: PatchSet,
    tracer: RayTracer,
    n_emitters: int,
    rays: int,
    make_rays,
    chunk: int | None = None,
    progress=None,
    stage: str = "rays",
    through=None,
    weights: np.ndarray | None = None,
    first: int = 0,
    merge_via: bool = False,
    order: np.ndarray | None = None,
) -> Hits:
    """Trace ``rays`` rays from each of the emitters ``first .. first + n_emitters - 1``
    and count what they hit (row r of the result is emitter ``first + r``).

    ``make_rays(index (k,)) -> (origins (k * rays, 3), directions (k * rays, 3))``, float32,
    emitter-major. Chunks of emitters are generated, traced and counted on the tracer's
    threads (numpy and Embree both release the GIL); each chunk comes back as a finished
    block of CSR rows, written into the matrix's arrays in order as it arrives
    (``gather_row_blocks``, at most 2 × threads chunks in flight): the stage holds the
    matrix once, 12 B per entry (int32 column, float64 value), at most 12 B per patch·ray
    (a row has at most one entry per ray), plus those chunks.

    ``through`` (an engine.daylight.DaylightScene, whose tracer is then used) lets rays
    cross glazing with its τ at their incidence, and holes, and counts what they reach
    beyond (``engine.daylight.follow_crossings``); without it glazing stops rays.
    ``merge_via``: add what they reach beyond into each chunk's rows on the threads
    (``Hits.direct`` is then every hit and ``Hits.via`` None), instead of returning it as a
    separate matrix.

    ``weights`` : (rays,) float, the weight of each ray of an emitter (the hemicube's delta
    form factors); fractions, escape and back-face fractions are then sums of weights, and
    a ray that crosses glazing carries its weight times τ. Default: every ray 1 / rays.

    ``order`` : (rays,) int, a permutation: ``make_rays`` returns each emitter's rays in
    this order (slot j holds its ray ``order[j]``, see ``hemisphere_ray_maker``). Hits are
    counted, and rays followed through glazing, in the rays' own order, so the result is
    bit for bit what the rays traced in their own order give (not with ``weights``).
    """
    if order is not None and weights is not None:
        raise ValueError("count_hits: a ray order with per-ray weights is not supported")
    n = patches.n_patches
    chunk = chunk or max(1, (1 << 16) // rays)
    if through is None:
        front_normal = np.ascontiguousarray(patches.normal[patches.triangle_front_patch], dtype=np.float32)
        # the patch seen from the front / back side of each triangle (-2: the black back of a
        # one-sided surface)
        side = np.empty((len(patches.triangles), 2), dtype=np.int32)
        side[:, 0] = patches.triangle_front_patch
        side[:, 1] = np.where(patches.triangle_back_patch >= 0, patches.triangle_back_patch, -2)
    else:
        from .daylight import follow_crossings

        tracer = through.tracer
        front_normal = np.ascontiguousarray(through.tri_normal, dtype=np.float32)
        side = np.ascontiguousarray(through.tri_side, dtype=np.int32)
        crossable = through.crossable
    crossings = through is not None and bool(crossable.any())  # else every ray stops at its hit
    escape = np.zeros(n_emitters)
    back = np.zeros(n_emitters)
    done = [0]

    def work(a: int, b: int):
        k = b - a
        o, d = make_rays(np.arange(first + a, first + b))
        d = np.ascontiguousarray(d, dtype=np.float32)
        tri = tracer.intersect_serial(o, d)
        if weights is None:
            per_row, cols, fractions, misses, backs = count_hits_block(
                tri, d, front_normal, side, k, rays, n, order
            )
            escape[a:b] = misses / rays
            back[a:b] = backs / rays
        else:
            per_row, cols, fractions, escape[a:b], back[a:b] = sum_hits_block(
                tri, d, front_normal, side, k, weights, n
            )
        extra = None
        if crossings:
            cross = np.flatnonzero(tri >= 0)
            cross = cross[crossable[tri[cross]]]
            if order is not None and len(cross):  # followed in the rays' own order
                cross = cross[np.argsort(cross - cross % rays + order[cross % rays], kind="stable")]
            if len(cross):
                w0 = None if weights is None else weights[cross % rays]
                c = follow_crossings(through, o[cross], d[cross], cross // rays, k, weight=w0)
                scale = 1.0 / rays if weights is None else 1.0
                escape[a:b] += c.escape * scale
                back[a:b] += c.back * scale
                via_r, via_c, via_w = c.via
                if merge_via:  # into this chunk's rows, grouped by row (stable: order kept)
                    keep = np.flatnonzero(via_w > 0)
                    keep = keep[np.argsort(via_r[keep], kind="stable")]
                    per_row, cols, fractions = add_entries_to_rows(
                        per_row, cols, fractions, via_r[keep], via_c[keep], via_w[keep] * scale, n
                    )
                    via = None
                else:
                    via = (via_r + a, via_c, via_w * scale)
                extra = (via, (c.transmitted[0] + a, c.transmitted[1], c.transmitted[2] * scale))
        done[0] += k
        if progress:
            progress(stage, min(1.0, done[0] / n_emitters))
        return per_row, cols, fractions, extra

    extras = []
    m = gather_row_blocks(
        tracer.imap_chunks(work, n_emitters, chunk), n_emitters, n, n_emitters * min(rays, n), extras
    )
    if through is None:
        return Hits(m, None, None, escape, back)

    def triples(j):
        got = [e[j] for e in extras if e[j] is not None]
        if not got:
            return sp.csr_matrix((n_emitters, n))
        r = np.concatenate([e[0] for e in got])
        c = np.concatenate([e[1] for e in got])
        w = np.concatenate([e[2] for e in got])
        return sp.csr_matrix((w, (r, c)), shape=(n_emitters, n))

    return Hits(m, None if merge_via else triples(0), triples(1), escape, back)


def fresh_array(count: int, dtype) -> np.ndarray:
    """An uninitialised (count,) array on fresh anonymous memory with transparent huge
    pages declined (``madvise(MADV_NOHUGEPAGE)``), where the platform has them.

    numpy advises huge pages for every allocation of 4 MiB or more; where the kernel then
    compacts memory on the first touch of each 2 MiB page (``defrag = madvise``, the common
    default), writing the matrix became the stage's largest cost after tracing (see
    ``benchmarks/scale_bench.py --profile``). The CSR arrays of the form factors are
    written once, in order, so huge pages buy them nothing. Untouched pages take no
    memory, as with ``np.empty``. ``import engine`` declines numpy's advice for the whole
    process (engine/memory.py) unless the user set ``NUMPY_MADVISE_HUGEPAGE``; these
    buffers, the largest the engine writes, decline it even then.
    """
    dtype = np.dtype(dtype)
    nbytes = max(int(count), 1) * dtype.itemsize
    flags = getattr(mmap, "MAP_PRIVATE", None), getattr(mmap, "MAP_ANONYMOUS", None)
    if None in flags:  # pragma: no cover - not POSIX
        return np.empty(count, dtype=dtype)
    buf = mmap.mmap(-1, nbytes, flags=flags[0] | flags[1])
    if hasattr(mmap, "MADV_NOHUGEPAGE"):
        buf.madvise(mmap.MADV_NOHUGEPAGE)
    return np.frombuffer(buf, dtype=dtype, count=count)


class _Entries:
    """A growing pair of CSR arrays (int32 columns, float64 values) on a buffer reserved at
    an upper bound: untouched pages of a fresh allocation take no memory, so only the
    entries written are resident; it grows by copying if the bound was too low. The
    buffers are ``fresh_array``s (no huge-page compaction on first touch)."""

    def __init__(self, capacity: int, index_type):
        self.indices = fresh_array(max(capacity, 1), index_type)
        self.data = fresh_array(max(capacity, 1), np.float64)
        self.size = 0

    def extend(self, cols: np.ndarray, values: np.ndarray) -> None:
        end = self.size + len(cols)
        if end > len(self.data):  # past the bound: grow (rare; only hits beyond panes)
            cap = max(end, 2 * len(self.data))
            indices, data = fresh_array(cap, self.indices.dtype), fresh_array(cap, np.float64)
            indices[: self.size] = self.indices[: self.size]
            data[: self.size] = self.data[: self.size]
            self.indices, self.data = indices, data
        self.indices[self.size : end] = cols
        self.data[self.size : end] = values
        self.size = end


def gather_row_blocks(
    blocks, n_rows: int, n: int, capacity: int, extras: list | None = None
) -> sp.csr_matrix:
    """CSR rows (n_rows, n) from consecutive blocks ``(per_row (k,), cols (e,) int32,
    values (e,), extra)``, consumed one by one as they arrive (``blocks`` may be a
    generator) and written straight into the matrix's arrays, so the matrix is built
    once: 12 B per entry (int32 column, float64 value), never a second copy. Arrays are
    reserved for ``capacity`` entries (at most ``RESERVE_MAX_ENTRIES``), an upper bound
    (rows of ray counts have at most one entry per ray: at most 12 B per patch·ray); its
    untouched part is never resident.
    Each block's ``extra`` is appended to ``extras`` where not None.
    """
    index_type = np.int32 if capacity < 2**31 and n < 2**31 else np.int64
    entries = _Entries(min(capacity, RESERVE_MAX_ENTRIES), index_type)
    indptr = np.zeros(n_rows + 1, dtype=np.int64)
    row = 0
    for per_row, cols, values, *extra in blocks:
        indptr[row + 1 : row + 1 + len(per_row)] = entries.size + np.cumsum(per_row)
        row += len(per_row)
        entries.extend(cols, values)
        if extras is not None and extra and extra[0] is not None:
            extras.append(extra[0])
        del cols, values, extra
    if row != n_rows:
        raise ValueError(f"row blocks gave {row} rows, expected {n_rows}")
    nnz = entries.size
    # int32 pointers and indices while they fit: scipy then copies neither
    ptr = indptr.astype(index_type) if nnz < 2**31 else indptr
    return sp.csr_matrix((entries.data[:nnz], entries.indices[:nnz], ptr), shape=(n_rows, n))


def hemisphere_ray_maker(patches: PatchSet, rays_per_patch: int, seed: int):
    """The rays of ``hemisphere_form_factors``: ``(make_rays, order)``.

    ``make_rays(idx (k,)) -> (origins_m (k * r, 3), directions (k * r, 3))``, float32,
    emitter-major, ``r = rays_per_patch``: stratified points on each patch and
    cosine-weighted directions from one scrambled Sobol' set with the patch's own seeded
    shift, origins offset along the normal (``ray_offset_m``); the same rays for a patch
    whatever else is asked for (benchmarks trace them raw with it).

    ``order`` (r,): within each patch the rays come in a coherent order, slot j holding
    the patch's ray ``order[j]`` (Sobol' point ``order[j]``): the points sorted once along
    a Hilbert curve over their direction coordinates (``coherent_order``), so consecutive
    rays leave in nearly the same direction (the per-patch shift moves them together, mod
    1). ``count_hits(order=order)`` counts them in their own order.
    """
    n = patches.n_patches
    r = int(rays_per_patch)
    samples = ShiftedSobol(r, 5, n, seed, stream=1)
    order = coherent_order(samples.base[3], samples.base[4])
    base = np.ascontiguousarray(samples.base[:, order])
    offset = np.float32(ray_offset_m(patches.diagonal_m))
    frames = Frames(patches.normal)
    sampler = PatchSampler(patches)
    quad = sampler.quad

    def make_rays(idx):
        origins = np.empty((len(idx) * r, 3), dtype=np.float32)
        dirs = np.empty((len(idx) * r, 3), dtype=np.float32)
        hemisphere_rays(
            idx, base, samples.shift, sampler.origin, sampler.edge_u, sampler.edge_v,
            frames.t1, frames.t2, frames.normal, offset, origins, dirs,
        )  # fmt: skip
        other = np.flatnonzero(~quad[idx])
        if len(other):  # patches that are not parallelograms: pick a triangle, then a point
            sub = idx[other]
            u = [x[:, order] for x in samples.dims(sub, (0, 1, 2, 3, 4))]
            pts = sampler.points(sub, u[0], u[1], u[2]) + offset * frames.normal[sub, None, :]
            rows = (other[:, None] * r + np.arange(r)[None, :]).ravel()
            origins[rows] = pts.reshape(-1, 3)
            dirs[rows] = frames.cosine_directions(sub, u[3], u[4]).reshape(-1, 3)
        return origins, dirs

    return make_rays, order


def hemisphere_form_factors(
    patches: PatchSet,
    tracer: RayTracer,
    rays_per_patch: int,
    seed: int,
    progress=None,
    through=None,
    rows: slice | None = None,
) -> FormFactors:
    """Estimate F by cosine-weighted hemisphere rays from every patch (see module doc).

    ``through`` (a DaylightScene): rays cross glazing with τ at their incidence and holes,
    and F_ij counts what they reach beyond (see ``count_hits``).

    ``rows`` : slice(a, b) computes only the rows of emitters a .. b-1 (matrix (b - a, n),
    escape and back-face fractions (b - a,)). Each patch's rays depend only on the seed and
    the patch (its own Cranley–Patterson shift of one Sobol' set), so the rows of any split
    are bit for bit the rows of the whole; ``assemble_row_blocks`` stacks them back."""
    n = patches.n_patches
    r = int(rays_per_patch)
    first, stop = row_range(rows, n)
    make_rays, order = hemisphere_ray_maker(patches, r, seed)
    hits = count_hits(
        patches, tracer, stop - first, r, make_rays, progress=progress, stage="form factors",
        through=through, first=first, merge_via=True, order=order,
    )  # fmt: skip
    return FormFactors(hits.total, hits.escape, hits.back, (stop - first) * r, "hemisphere", hits.transmitted)


def row_range(rows: slice | None, n: int) -> tuple[int, int]:
    """(first, stop) emitter rows of ``rows`` (None: all n); ValueError for a step ≠ 1."""
    if rows is None:
        return 0, n
    first, stop, step = rows.indices(n)
    if step != 1:
        raise ValueError(f"rows must be a contiguous slice (step 1), got step {step}")
    return first, max(first, stop)


def assemble_row_blocks(blocks) -> FormFactors:
    """The form factors of consecutive row blocks (``hemisphere_form_factors(..., rows=)``
    over a..b, b..c, ...) stacked in row order into one ``FormFactors``.

    blocks : sequence of FormFactors with the same number of columns n and method
    """
    blocks = list(blocks)
    if not blocks:
        raise ValueError("assemble_row_blocks needs at least one block")
    n = blocks[0].matrix.shape[1]
    methods = {b.method for b in blocks}
    if len(methods) != 1 or any(b.matrix.shape[1] != n for b in blocks):
        raise ValueError("row blocks must share the method and the number of columns")
    with_t = [b.transmitted is not None for b in blocks]
    if any(with_t) and not all(with_t):
        raise ValueError("row blocks must all carry transmitted light or none")

    def stack(matrices):  # each row's entries kept as they are: bit for bit the whole
        mats = [sp.csr_matrix(m) for m in matrices]
        blocks = ((np.diff(m.indptr), m.indices, m.data) for m in mats)
        return gather_row_blocks(blocks, sum(m.shape[0] for m in mats), n, sum(m.nnz for m in mats))

    return FormFactors(
        stack(b.matrix for b in blocks),
        np.concatenate([b.escape_fraction for b in blocks]),
        np.concatenate([b.backface_fraction for b in blocks]),
        int(sum(b.rays for b in blocks)),
        blocks[0].method,
        stack(b.transmitted for b in blocks) if all(with_t) else None,
    )


GAUSS_2 = np.array([0.5 - 0.5 / np.sqrt(3), 0.5 + 0.5 / np.sqrt(3)])  # 2-point Gauss–Legendre on [0, 1]


def patch_quadrature(patches: PatchSet, rule=TRI_RULE_2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature points over every patch: the 2 × 2 Gauss–Legendre rule (exact to degree
    3) on parallelogram patches, ``rule`` on each triangle of the others.

    returns (points_m (q, 3), weights (q,) summing to 1 per patch, patch (q,))
    """
    quad, corners = parallelogram_patches(patches)
    owner = np.repeat(np.arange(patches.n_patches), np.diff(patches.patch_triangle_ptr))
    other = ~quad[owner]
    bary, w = rule
    tri_idx = patches.patch_triangles[other]
    v = patches.vertices_m[patches.triangles[tri_idx]]  # (m, 3, 3)
    tri_pts = np.einsum("qk,mkd->mqd", bary, v).reshape(-1, 3)
    frac = patches.triangle_area_m2[tri_idx] / patches.area_m2[owner[other]]
    tri_w = (frac[:, None] * w[None, :]).ravel()
    q = np.flatnonzero(quad)
    su, sv = np.meshgrid(GAUSS_2, GAUSS_2)
    c = corners[q]
    quad_pts = (
        c[:, None, 0]
        + su.reshape(1, -1, 1) * (c[:, None, 1] - c[:, None, 0])
        + sv.reshape(1, -1, 1) * (c[:, None, 2] - c[:, None, 0])
    ).reshape(-1, 3)
    pts = np.concatenate([quad_pts, tri_pts])
    weights = np.concatenate([np.full(4 * len(q), 0.25), tri_w])
    patch = np.concatenate([np.repeat(q, 4), np.repeat(owner[other], len(w))])
    return pts, weights, patch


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
