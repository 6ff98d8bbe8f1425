"""The compiled kernels compute what the numpy formulation computes."""

from __future__ import annotations

import numpy as np

from engine.formfactors import PatchSampler
from engine.kernels import count_hits_block, hemisphere_rays
from engine.patches import build_patches
from engine.rooms import box_surfaces
from engine.sampling import Frames, ShiftedSobol
from engine.scene import load_scene
from tests.conftest import scene_dict


def test_hemisphere_rays_match_the_sampling_formulas():
    patches = build_patches(load_scene(scene_dict(box_surfaces(2.0, 3.0, 2.5))), 0.5)
    n, r = patches.n_patches, 64
    samples = ShiftedSobol(r, 5, n, seed=3, stream=1)
    sampler, frames = PatchSampler(patches), Frames(patches.normal)
    assert sampler.quad.all()
    idx = np.arange(5, 25)
    o = np.empty((len(idx) * r, 3), np.float32)
    d = np.empty_like(o)
    hemisphere_rays(
        idx,
        samples.base,
        samples.shift,
        sampler.origin,
        sampler.edge_u,
        sampler.edge_v,
        frames.t1,
        frames.t2,
        frames.normal,
        np.float32(1e-5),
        o,
        d,
    )
    u = samples.dims(idx, (0, 1, 2, 3, 4))
    ref_o = sampler.points(idx, u[0], u[1], u[2]) + np.float32(1e-5) * frames.normal[idx, None, :]
    ref_d = frames.cosine_directions(idx, u[3], u[4])
    np.testing.assert_allclose(o, ref_o.reshape(-1, 3), atol=1e-6)
    np.testing.assert_allclose(d, ref_d.reshape(-1, 3), atol=1e-6)
    # cosine-weighted: unit length, in the patch's hemisphere
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", d, np.repeat(frames.normal[idx], r, axis=0)) > 0)


def test_count_hits_block_matches_a_bincount():
    rng = np.random.default_rng(11)
    t, n, k, rays = 40, 30, 7, 50
    front_normal = rng.normal(size=(t, 3)).astype(np.float32)
    side = np.stack(
        [rng.integers(0, n, t), np.where(rng.random(t) < 0.5, rng.integers(0, n, t), -2)], axis=1
    ).astype(np.int32)
    tri = np.where(rng.random(k * rays) < 0.1, -1, rng.integers(0, t, k * rays)).astype(np.int32)
    dirs = rng.normal(size=(k * rays, 3)).astype(np.float32)
    per_row, cols, fractions, misses, backs = count_hits_block(tri, dirs, front_normal, side, k, rays, n)
    # the numpy formulation
    hit = tri >= 0
    tt = np.where(hit, tri, 0)
    from_back = np.einsum("ij,ij->i", dirs, front_normal[tt]) >= 0
    seen = np.where(hit, side[tt, from_back.astype(int)], -1)
    rows = np.repeat(np.arange(k), rays)
    dense = np.zeros((k, n), int)
    np.add.at(dense, (rows[seen >= 0], seen[seen >= 0]), 1)
    np.testing.assert_array_equal(per_row, (dense > 0).sum(axis=1))
    rows_of_entries = np.repeat(np.arange(k), per_row)
    got = np.zeros((k, n))
    got[rows_of_entries, cols] = fractions
    np.testing.assert_array_equal(got, dense / rays)  # each (row, column) once, count / rays
    assert len(set(zip(rows_of_entries, cols, strict=True))) == len(cols)
    np.testing.assert_array_equal(misses, (seen == -1).reshape(k, rays).sum(axis=1))
    np.testing.assert_array_equal(backs, (seen == -2).reshape(k, rays).sum(axis=1))
