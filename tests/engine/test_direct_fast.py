"""The compiled and chunked paths of a Lambertian panel's direct light (issue 13, "Large
scenes") against the general ones they stand in for, and the analytic form factor."""

from __future__ import annotations

import numpy as np
import pytest

from engine.contour import contour_form_factor
from engine.daylight import daylight_scene, segment_transmittance
from engine.patches import build_patches
from engine.rays import CHUNK_RAYS, RayTracer, ray_offset_m
from engine.rooms import box_surfaces, desk_surfaces
from engine.scene import load_scene
from engine.sources.luminaire import AreaSource, grid_visibility, panel_form_factor, visibility
from tests.conftest import scene_dict
from tests.engine.test_direct import corner_ff  # Howell's catalogue, B-3

SQUARE = np.array([[-0.5, -0.5, 2.0], [-0.5, 0.5, 2.0], [0.5, 0.5, 2.0], [0.5, -0.5, 2.0]])  # faces down


def test_panel_form_factor_is_the_contour_integral_and_howells_value():
    rng = np.random.default_rng(7)
    m = 20_000
    pts = np.c_[rng.uniform(-3, 3, m), rng.uniform(-3, 3, m), rng.uniform(-1, 3, m)]
    nrm = rng.normal(size=(m, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    f = panel_form_factor(pts, nrm, SQUARE)
    ref = contour_form_factor(pts, nrm, SQUARE[None])
    # the same sum: agreement to rounding, over receivers in front, behind, above the panel
    # and with the panel cut by their tangent plane
    np.testing.assert_allclose(f, ref, rtol=0, atol=1e-14)
    assert (ref == 0).sum() > m // 4 and (ref > 0).sum() > m // 4
    # centre under the square, facing up: four corner rectangles of 0.5 × 0.5 at h = 2
    up = np.array([[0.0, 0.0, 1.0]])
    centre = panel_form_factor(np.zeros((1, 3)), up, SQUARE)[0]
    assert centre == pytest.approx(4 * corner_ff(0.5, 0.5, 2.0), rel=1e-12)


def test_culled_receivers_get_exactly_zero():
    # above the panel (behind its emitting face) and facing away from it: no light at all,
    # whatever the tracer says
    pts = np.array([[0.0, 0.0, 2.5], [0.0, 0.0, 0.0], [3.0, 0.0, 1.0]])
    nrm = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    src = AreaSource("p", SQUARE, 100.0, 100.0 * np.pi)

    class Blind:
        """A tracer that must not be asked about segments that cannot carry light."""

        def occluded(self, origins_m, targets_m):
            raise AssertionError(f"traced {len(origins_m)} segments for culled receivers")

    assert np.array_equal(src.illuminance_lx(pts, nrm, Blind(), 1e-4), np.zeros(3))


def _room():
    doc = scene_dict(
        box_surfaces(6.0, 4.0, 3.0) + desk_surfaces("desk", 2.0, 1.5),
        materials={"wall": {"reflectance": 0.5}, "desk": {"reflectance": 0.4}},
        settings={"patch_size_m": 0.5},
    )
    scene = load_scene(doc)
    patches = build_patches(scene, 0.5)
    tau = np.zeros(patches.n_patches)
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    return patches, tracer, daylight_scene(scene, patches, tau, 0.5, tracer)


def test_opaque_scene_visibility_is_segment_transmittance():
    # nothing transmits: one occlusion query per segment gives what following the hits
    # does (0 behind the desk, 1 in the clear), chunk by chunk as in one batch
    _, tracer, ds = _room()
    assert not ds.crossable.any()
    rng = np.random.default_rng(3)
    m = 3 * CHUNK_RAYS // 4 + 17  # several chunks of 16 targets each
    origins = np.c_[rng.uniform(0.1, 5.9, m), rng.uniform(0.1, 3.9, m), rng.uniform(0.01, 1.5, m)]
    targets = np.c_[rng.uniform(0.5, 5.5, 16), rng.uniform(0.5, 3.5, 16), np.full(16, 2.9)]
    o, t = np.repeat(origins, 16, axis=0), np.tile(targets, (m, 1))
    ref = segment_transmittance(ds, o, t).reshape(m, 16)
    assert 0.02 < ref.mean() < 0.98  # the desk shadows some segments
    np.testing.assert_array_equal(visibility(ds, o, t).reshape(m, 16), ref)
    np.testing.assert_array_equal(grid_visibility(ds, origins, targets), ref)
    np.testing.assert_array_equal(grid_visibility(tracer, origins, targets), ref)


def test_panel_illuminance_in_the_room_matches_the_general_path():
    # E = π L F × visible fraction on every patch centroid: the compiled form factor and
    # chunked shadow rays against contour_form_factor and segment_transmittance
    patches, _, ds = _room()
    poly = np.array([[2.5, 1.5, 2.9], [2.5, 2.5, 2.9], [3.5, 2.5, 2.9], [3.5, 1.5, 2.9]])
    src = AreaSource("p", poly, 1000.0, 1000.0 * np.pi)
    pts, nrm = patches.centroid_m, patches.normal
    off = ray_offset_m(patches.diagonal_m)
    e = src.illuminance_lx(pts, nrm, ds, off)
    f = contour_form_factor(pts, nrm, poly[None])
    lit = np.flatnonzero(f > 0)
    vis = np.ones(len(pts))
    for k in lit:  # the 2 × 2 grid, 4 × 4 where it disagrees, point by point
        o = pts[k] + off * nrm[k]
        seen = segment_transmittance(ds, np.tile(o, (4, 1)), src.grid_points_m(2))
        if seen.min() != seen.max():
            seen = segment_transmittance(ds, np.tile(o, (16, 1)), src.grid_points_m(4))
        vis[k] = seen.mean()
    np.testing.assert_allclose(e, np.pi * 1000.0 * f * vis, rtol=1e-13, atol=1e-12)
    assert (vis[lit] < 1).any() and (vis[lit] == 1).any()
