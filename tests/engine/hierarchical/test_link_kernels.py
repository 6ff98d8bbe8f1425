"""The compiled link kernels (engine.kernels) against the numpy functions they replace
and against Howell's catalogue."""

from __future__ import annotations

import numpy as np
import pytest

from engine.hierarchical.clusters import (
    kernel_form_factors,
    nodes_facing,
    pair_terms,
    shaft_clear,
    shaft_clear_fast,
)
from engine.hierarchical.links import (
    candidate_form_factors,
    facing,
    shafts_clear,
    unoccluded_form_factors,
    visibility,
)
from engine.hierarchical.sensors import _in_front, _unoccluded
from engine.kernels import point_element_form_factors, point_polygon_form_factor
from tests.engine.hierarchical.test_clusters import clusters_of, furnished_room
from tests.engine.test_direct import corner_ff


def test_point_polygon_form_factor_against_howell():
    # a receiver at the origin facing up (+z), a 2 × 3 m rectangle 1.5 m above with one
    # corner over it, wound so its front faces down (towards the receiver)
    poly = np.array([[0, 0, 1.5], [0, 3, 1.5], [2, 3, 1.5], [2, 0, 1.5]], float)
    clip = np.empty((5, 3))
    f = point_polygon_form_factor(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, poly, clip)
    assert f == pytest.approx(corner_ff(2.0, 3.0, 1.5), rel=1e-12)  # Howell's catalogue B-3
    # seen from behind: nothing
    assert point_polygon_form_factor(0.0, 0.0, 3.0, 0.0, 0.0, 1.0, poly, clip) == 0.0
    # a receiver facing +x under a 4 × 3 m rectangle that straddles its tangent plane
    # x = 0: clipped, it sees exactly the x ≥ 0 half, a polygon wholly in front
    wide = np.array([[-2, 0, 1.5], [-2, 3, 1.5], [2, 3, 1.5], [2, 0, 1.5]], float)
    half = np.array([[0, 0, 1.5], [0, 3, 1.5], [2, 3, 1.5], [2, 0, 1.5]], float)
    clipped = point_polygon_form_factor(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, wide, clip)
    whole = point_polygon_form_factor(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, half, clip)
    assert clipped > 0.02 and clipped == pytest.approx(whole, rel=1e-12)
    from engine.contour import contour_form_factor

    ref = contour_form_factor(np.zeros((1, 3)), np.array([[1.0, 0, 0]]), wide[None])[0]
    assert clipped == pytest.approx(ref, rel=1e-12)


@pytest.fixture(scope="module")
def room():
    scene = furnished_room()
    _, forest, cl, _, off = clusters_of(scene)
    forest.subdivide(np.arange(0, forest.n, 3))  # some children, so pairs of all levels
    forest.subdivide(np.flatnonzero(forest.level == 1)[::5])
    return forest, cl, off


def test_element_link_kernel_matches_numpy(room):
    forest, _, off = room
    rng = np.random.default_rng(3)
    r = rng.integers(0, forest.n, 20000)
    s = rng.integers(0, forest.n, 20000)
    ok, f0, wholly = candidate_form_factors(forest, r, s, off)
    want = facing(forest, r, s, off)
    np.testing.assert_array_equal(ok, want)
    pr, ps = forest.polygons_m(r), forest.polygons_m(s)
    s_all = np.einsum("kqi,ki->kq", ps - forest.origin_m[r, None, :], forest.normal[r]).min(axis=1) > off
    r_all = np.einsum("kqi,ki->kq", pr - forest.origin_m[s, None, :], forest.normal[s]).min(axis=1) > off
    np.testing.assert_array_equal(wholly, want & s_all & r_all)
    assert 0.1 < wholly.mean() < want.mean()
    assert 0.2 < want.mean() < 0.9  # both kinds of pair are tested
    ref = unoccluded_form_factors(forest, r[want], s[want], off)
    # same formulas, different summation order: agreement to rounding
    np.testing.assert_allclose(f0[want], ref, rtol=1e-10, atol=1e-14)
    assert (f0[~want] == 0).all()


def test_point_element_kernel_matches_numpy(room):
    forest, _, off = room
    rng = np.random.default_rng(4)
    k = 20000
    pts = rng.uniform([0, 0, 0.1], [5, 6, 2.9], (k, 3))
    nrm = rng.normal(size=(k, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    s = rng.integers(0, forest.n, k)
    ok, f0 = point_element_form_factors(
        pts, nrm, s, forest.origin_m, forest.edge_u_m, forest.edge_v_m, forest.normal, off
    )
    want = _in_front(forest, s, pts, nrm, off)
    np.testing.assert_array_equal(ok, want)
    ref = _unoccluded(forest, s[want], pts[want], nrm[want])
    np.testing.assert_allclose(f0[want], ref, rtol=1e-10, atol=1e-14)


def test_cluster_kernels_match_numpy(room):
    _, cl, off = room
    rng = np.random.default_rng(5)
    r = rng.integers(0, cl.n_nodes, 20000)
    s = rng.integers(0, cl.n_nodes, 20000)
    ok, separated, f0 = pair_terms(cl, r, s, off, 3.0)
    want_ok, wholly = nodes_facing(cl, r, s, off)
    d = np.linalg.norm(cl.centroid_m[r] - cl.centroid_m[s], axis=1)
    want_sep = want_ok & wholly & (d > 3.0 * (cl.radius_m[r] + cl.radius_m[s]))
    np.testing.assert_array_equal(ok, want_ok)
    np.testing.assert_array_equal(separated, want_sep)
    assert want_sep.sum() > 100
    np.testing.assert_allclose(f0[want_sep], kernel_form_factors(cl, r[want_sep], s[want_sep]), rtol=1e-12)
    # the shaft test, on every pair (not only the separated ones: more occluders meet)
    la, ha, lb, hb = cl.lo_m[r], cl.hi_m[r], cl.lo_m[s], cl.hi_m[s]
    own_a, own_b = cl.surface[r], cl.surface[s]
    got = shaft_clear_fast(cl, la, ha, lb, hb, own_a, own_b, off)
    want = shaft_clear(cl, la, ha, lb, hb, (own_a, own_b), off)
    np.testing.assert_array_equal(got, want)
    assert 0.05 < want.mean() < 0.95
    # one own surface (a sensor point as a box): the same array twice
    p = rng.uniform([0, 0, 0.5], [5, 6, 1.0], (len(s), 3))
    got = shaft_clear_fast(cl, lb, hb, p, p, own_b, own_b, off)
    np.testing.assert_array_equal(got, shaft_clear(cl, lb, hb, p, p, (own_b,), off))


def test_links_with_a_clear_shaft_cast_no_rays_and_lose_nothing():
    # On the furnished room (desks between floor, walls and ceiling) the links marked
    # clear by links.shafts_clear get visibility 1 without rays: every one of their four
    # rays arrives when traced, and the others keep their traced visibility.
    scene = furnished_room()
    _, forest, cl, tracer, off = clusters_of(scene)
    forest.subdivide(np.arange(forest.n))
    rng = np.random.default_rng(6)
    r = rng.integers(0, forest.n, 30000)
    s = rng.integers(0, forest.n, 30000)
    ok, _, wholly = candidate_form_factors(forest, r, s, off)
    r, s, wholly = r[ok], s[ok], wholly[ok]
    clear = shafts_clear(forest, cl, r, s, wholly, off)
    assert 0.1 < clear.mean() < 0.9  # both kinds
    traced = visibility(forest, r, s, tracer, off)
    assert (traced[clear] == 1.0).all()
    before = tracer.rays_cast
    skipped = visibility(forest, r, s, tracer, off, clear)
    assert tracer.rays_cast - before == 4 * (~clear).sum()
    np.testing.assert_array_equal(skipped, traced)
    assert (traced[~clear] < 1).any()  # the shaft test is not vacuous: some are blocked
