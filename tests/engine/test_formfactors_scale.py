"""The form-factor stage's fast paths (issue 13, "Large scenes") give the matrix the plain
paths give, bit for bit, and keep its invariants."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from engine.formfactors import count_hits, fresh_array, hemisphere_form_factors, hemisphere_ray_maker
from engine.kernels import count_hits_block
from engine.patches import build_patches
from engine.rays import RayTracer
from engine.rooms import box_surfaces
from engine.sampling import coherent_order, hilbert_index, sobol_points
from engine.scene import load_scene
from tests.conftest import scene_dict
from tests.engine.test_formfactors import _assert_same_csr, _assert_same_form_factors, _glazed_site_office


def _patches(surfaces, patch_size_m: float):
    patches = build_patches(load_scene(scene_dict(surfaces)), patch_size_m)
    return patches, RayTracer(patches.vertices_m, patches.triangles)


def _open_box_with_a_one_sided_shelf():
    """A 3 × 4 × 2.5 m box without its ceiling (rays escape) and a one-sided panel facing
    down at 1.2 m (rays from above meet its black back)."""
    surfaces = [s for s in box_surfaces(3.0, 4.0, 2.5) if s["name"] != "ceiling"]
    shelf = [[0.5, 0.5, 1.2], [0.5, 2.0, 1.2], [2.0, 2.0, 1.2], [2.0, 0.5, 1.2]]  # normal −z
    return [*surfaces, {"name": "shelf", "material": "wall", "vertices": shelf}]


# ---------------------------------------------------------------- the coherent ray order


@pytest.mark.parametrize("bits", [1, 2, 3, 5])
def test_hilbert_index_visits_every_cell_by_unit_steps(bits):
    g = 1 << bits
    x, y = (a.ravel() for a in np.meshgrid(np.arange(g), np.arange(g), indexing="ij"))
    d = hilbert_index(x, y, bits)
    np.testing.assert_array_equal(np.sort(d), np.arange(g * g))  # a bijection onto 0 .. g² − 1
    o = np.argsort(d)
    steps = np.abs(np.diff(x[o])) + np.abs(np.diff(y[o]))
    np.testing.assert_array_equal(steps, 1)  # each cell next to the one before


def test_coherent_order_puts_nearby_points_together():
    u = sobol_points(1024, 2, seed=4)
    order = coherent_order(u[:, 0], u[:, 1])
    np.testing.assert_array_equal(np.sort(order), np.arange(1024))
    step_sobol = np.linalg.norm(np.diff(u, axis=0), axis=1).mean()
    step_sorted = np.linalg.norm(np.diff(u[order], axis=0), axis=1).mean()
    # Sobol' points in sequence jump across the square (≈ 0.5); along the curve they move
    # by about a cell (1/16)
    assert step_sobol > 0.4
    assert step_sorted < 0.1


def _sample_order_maker(patches, r, seed):
    """The stage's rays put back in their own (Sobol') order within each patch."""
    make_rays, order = hemisphere_ray_maker(patches, r, seed)
    back = np.argsort(order)

    def make(idx):
        o, d = make_rays(idx)
        k = len(idx)
        return o.reshape(k, r, 3)[:, back].reshape(-1, 3), d.reshape(k, r, 3)[:, back].reshape(-1, 3)

    return make, order


def test_coherent_order_gives_the_sample_order_matrix_bit_for_bit_through_glazing():
    # the site office: glazing (rays followed beyond the panes) and patches that are not
    # parallelograms (the triangle path of the ray maker)
    s, patches, through = _glazed_site_office()
    r = s.rays_per_patch
    tracer, ds = through()
    got = hemisphere_form_factors(patches, tracer, r, s.seed, through=ds)
    make, order = _sample_order_maker(patches, r, s.seed)
    assert not np.array_equal(order, np.arange(r))  # the stage does trace in another order
    tracer, ds = through()
    ref = count_hits(patches, tracer, patches.n_patches, r, make, through=ds, merge_via=True)
    assert ref.transmitted.nnz > 0 and got.transmitted.nnz > 0
    _assert_same_csr(got.matrix, ref.direct)
    _assert_same_csr(got.transmitted, ref.transmitted)
    np.testing.assert_array_equal(got.escape_fraction, ref.escape)
    np.testing.assert_array_equal(got.backface_fraction, ref.back)


def test_count_hits_block_in_a_ray_order_equals_the_rays_in_their_own_order():
    rng = np.random.default_rng(5)
    t, n, k, rays = 60, 25, 6, 40
    front_normal = rng.normal(size=(t, 3)).astype(np.float32)
    # patches, black backs (-2) and holes (-3: nothing seen, neither escape nor back)
    side = np.stack([rng.integers(0, n, t), rng.choice([-3, -2, 3, 7, 11], t)], axis=1).astype(np.int32)
    side[:5, 0] = -3
    tri = np.where(rng.random(k * rays) < 0.1, -1, rng.integers(0, t, k * rays)).astype(np.int32)
    dirs = rng.normal(size=(k * rays, 3)).astype(np.float32)
    order = rng.permutation(rays)
    slots = (np.arange(k)[:, None] * rays + order[None, :]).ravel()  # slot j holds ray order[j]
    plain = count_hits_block(tri, dirs, front_normal, side, k, rays, n)
    permuted = count_hits_block(tri[slots], dirs[slots], front_normal, side, k, rays, n, order)
    for a, b in zip(plain, permuted, strict=True):
        np.testing.assert_array_equal(a, b)
    # and the plain counts are the numpy formulation's
    seen = np.where(
        tri < 0,
        -1,
        side[
            np.maximum(tri, 0),
            (np.einsum("ij,ij->i", dirs, front_normal[np.maximum(tri, 0)]) >= 0).astype(int),
        ],
    ).reshape(k, rays)
    per_row, cols, fractions, misses, backs = plain
    np.testing.assert_array_equal(misses, (seen == -1).sum(axis=1))
    np.testing.assert_array_equal(backs, (seen == -2).sum(axis=1))
    assert (seen == -3).any()
    rows = np.repeat(np.arange(k), per_row)
    dense = np.zeros((k, n))
    dense[rows, cols] = fractions
    for row in range(k):
        np.testing.assert_array_equal(dense[row], np.bincount(seen[row][seen[row] >= 0], minlength=n) / rays)
        first_hits = [int(c) for c in dict.fromkeys(seen[row][seen[row] >= 0])]
        np.testing.assert_array_equal(cols[rows == row], first_hits)  # columns in first-hit order


# ---------------------------------------------------------------- assembly and invariants


def test_matrix_is_the_same_whatever_the_threads_and_chunks():
    # chunks finish out of order on the threads and are written in order: the matrix is the
    # serial one (one thread, one patch per chunk) bit for bit
    patches, _ = _patches(_open_box_with_a_one_sided_shelf(), 0.4)
    n, r = patches.n_patches, 64
    make, order = hemisphere_ray_maker(patches, r, 7)
    runs = {}
    for threads, chunk in ((1, 1), (1, None), (2, 1), (2, 3), (2, None), (4, 17)):
        tracer = RayTracer(patches.vertices_m, patches.triangles, threads=threads)
        runs[threads, chunk] = count_hits(patches, tracer, n, r, make, chunk=chunk, order=order)
    serial = runs[1, 1]
    assert serial.direct.nnz > 5 * n
    for key, hits in runs.items():
        _assert_same_csr(hits.direct, serial.direct)
        np.testing.assert_array_equal(hits.escape, serial.escape, err_msg=str(key))
        np.testing.assert_array_equal(hits.back, serial.back, err_msg=str(key))


def test_every_ray_is_counted_once_row_sums_plus_escape_and_back_are_one():
    patches, tracer = _patches(_open_box_with_a_one_sided_shelf(), 0.4)
    ff = hemisphere_form_factors(patches, tracer, 256, 3)
    rows = np.asarray(ff.matrix.sum(axis=1)).ravel()
    np.testing.assert_allclose(rows + ff.escape_fraction + ff.backface_fraction, 1.0, rtol=0, atol=1e-12)
    assert ff.escape_fraction.max() > 0.1 and ff.backface_fraction.max() > 0.01  # both occur
    # closed box: the rows are 1 − escape, and (watertight) almost nothing escapes
    patches, tracer = _patches(box_surfaces(3.0, 4.0, 2.5), 0.4)
    ff = hemisphere_form_factors(patches, tracer, 256, 3)
    rows = np.asarray(ff.matrix.sum(axis=1)).ravel()
    np.testing.assert_allclose(rows, 1.0 - ff.escape_fraction, rtol=0, atol=1e-12)
    assert ff.backface_fraction.max() == 0.0 and ff.escape_fraction.max() <= 0.01


def test_row_blocks_of_the_coherent_stage_equal_the_whole():
    # the split contract (rows of any split are the rows of the whole) with the chunking
    # cut inside blocks and a multi-threaded tracer
    from engine.formfactors import assemble_row_blocks

    patches, _ = _patches(_open_box_with_a_one_sided_shelf(), 0.4)
    n = patches.n_patches
    whole = hemisphere_form_factors(patches, RayTracer(patches.vertices_m, patches.triangles), 128, 9)
    cuts = [0, 1, 65, n // 2, n - 3, n]
    blocks = [
        hemisphere_form_factors(
            patches, RayTracer(patches.vertices_m, patches.triangles, threads=2), 128, 9, rows=slice(a, b)
        )
        for a, b in itertools.pairwise(cuts)
    ]
    _assert_same_form_factors(whole, assemble_row_blocks(blocks))


# ---------------------------------------------------------------- memory


def test_fresh_array_is_writable_memory_that_declines_huge_pages():
    a = fresh_array(3_000_000, np.int32)
    assert a.shape == (3_000_000,) and a.dtype == np.int32 and a.flags.writeable
    a[:] = np.arange(3_000_000, dtype=np.int32)
    assert int(a[-1]) == 2_999_999
    try:
        smaps = open("/proc/self/smaps").read().split("\n")
    except OSError:
        pytest.skip("no /proc/self/smaps")
    addr = a.__array_interface__["data"][0]
    for k, line in enumerate(smaps):
        head = line.split(" ", 1)[0]
        if "-" in head and all(c in "0123456789abcdef-" for c in head):
            lo, hi = (int(x, 16) for x in head.split("-"))
            if lo <= addr < hi:
                flags = next(x for x in smaps[k:] if x.startswith("VmFlags:"))
                assert " nh" in flags  # MADV_NOHUGEPAGE: no compaction on first touch
                return
    pytest.fail("the array's mapping is not in /proc/self/smaps")


def test_stage_transients_are_bounded_by_the_chunks_in_flight():
    # the stage holds the matrix (12 B per entry, at most one entry per ray) plus the
    # chunks in flight (2 × threads, each CHUNK_RAYS rays: origins and directions 24 B,
    # hit triangles and Embree's distances 8 B per ray), whatever the number of patches;
    # numpy's allocations are traced (the matrix itself sits on fresh_array's mappings)
    import tracemalloc

    from engine.rays import CHUNK_RAYS

    patches, _ = _patches(box_surfaces(6.0, 8.0, 3.0), 0.2)
    tracer = RayTracer(patches.vertices_m, patches.triangles, threads=2)
    r = 1024
    assert (
        patches.n_patches * r * 24 > 8 * (2 * tracer.threads + 2) * CHUNK_RAYS * 32
    )  # all rays would not fit
    hemisphere_form_factors(patches, tracer, r, 1, rows=slice(0, 8))  # kernels and BVH ready
    tracemalloc.start()
    try:
        ff = hemisphere_form_factors(patches, tracer, r, 1)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert ff.matrix.nnz > patches.n_patches * 100
    assert peak < (2 * tracer.threads + 2) * CHUNK_RAYS * 32 + patches.n_patches * 64
