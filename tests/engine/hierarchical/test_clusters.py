"""Root clusters (engine.hierarchical.clusters): the tree, the cluster links' coverage and
form factors, the shaft test, bounded-memory evaluation, and the clustered linking against
the exhaustive root-pair linking on a furnished room."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from engine.hierarchical import HierarchySettings, hierarchical_radiosity, scene_sources
from engine.hierarchical.clusters import (
    build_clusters,
    link_clusters,
    shaft_clear,
    top_pairs,
)
from engine.hierarchical.elements import forest_from_patches
from engine.hierarchical.links import facing
from engine.hierarchical.method import patch_reflectance, root_groups
from engine.hierarchical.sensors import element_exitance_lm_m2, gathered_indirect_lx
from engine.patches import build_patches
from engine.rays import RayTracer, ray_offset_m
from engine.rooms import office
from engine.scene import load_scene
from engine.sensors import sensor_layouts, stacked_sensors

ROOT_M = 0.5


def furnished_room():
    """A 5 × 6 × 3 m office with four ceiling panels and two desks (tops and modesty
    panels, two-sided): occluders between floor, walls and ceiling."""
    doc = office(width_m=5.0, depth_m=6.0, panels=(2, 2), desks=2, patch_size_m=ROOT_M)
    doc["settings"]["mesh"] = "adaptive"
    return load_scene(doc)


def clusters_of(scene, root_m=ROOT_M):
    ps = build_patches(scene, root_m)
    forest = forest_from_patches(ps, patch_reflectance(scene, ps))
    cl = build_clusters(forest, root_groups(ps), ps.element, ps.n_patches)
    tracer = RayTracer(ps.vertices_m, ps.triangles)
    return ps, forest, cl, tracer, ray_offset_m(ps.diagonal_m)


def node_members(cl, x):
    n = cl.n_roots
    return np.array([x]) if x < n else cl.order[cl.start[x - n] : cl.stop[x - n]]


def test_cluster_tree_partitions_every_surface_side():
    ps, forest, cl, _, _ = clusters_of(furnished_room())
    n = cl.n_roots
    groups = root_groups(ps)
    # one top per surface side, covering its roots
    assert len(cl.tops) == len(np.unique(groups))
    covered = np.concatenate([node_members(cl, t) for t in cl.tops])
    np.testing.assert_array_equal(np.sort(covered), np.arange(n))
    for k in range(cl.n_clusters):
        mem = node_members(cl, n + k)
        assert len(np.unique(groups[mem])) == 1  # coplanar: one side, one normal, one ρ
        kids = [node_members(cl, c) for c in cl.children[k]]
        np.testing.assert_array_equal(np.sort(np.concatenate(kids)), np.sort(mem))
        assert cl.area_m2[n + k] == pytest.approx(forest.area_m2[mem].sum(), rel=1e-12)
        # the bounding box holds every member's polygon
        poly = forest.polygons_m(mem).reshape(-1, 3)
        assert (poly >= cl.lo_m[n + k] - 1e-12).all() and (poly <= cl.hi_m[n + k] + 1e-12).all()
    np.testing.assert_allclose(cl.quad_w.sum(axis=1), 1.0, rtol=1e-12)


def test_node_values_and_lift_are_adjoint():
    # node_values reads a cluster's area-weighted mean, lift pushes a node's value to all
    # its roots: flux read = flux pushed, Σ_nodes A y · node_values(b) = Σ_roots A b · lift(y)
    _, forest, cl, _, _ = clusters_of(furnished_room())
    rng = np.random.default_rng(3)
    b = rng.random(cl.n_roots)
    y = rng.random(cl.n_nodes)
    lhs = (cl.area_m2 * y) @ cl.node_values(b)
    rhs = (forest.area_m2[: cl.n_roots] * b) @ cl.lift(y)
    assert lhs == pytest.approx(rhs, rel=1e-12)
    # and against the members directly, for one cluster
    k = cl.n_clusters // 2
    mem = node_members(cl, cl.n_roots + k)
    a = forest.area_m2[mem]
    assert cl.node_values(b)[cl.n_roots + k] == pytest.approx(a @ b[mem] / a.sum(), rel=1e-12)


def test_every_facing_root_pair_is_covered_exactly_once():
    # The cluster stage replaces the O(roots²) candidate list: every ordered pair of roots
    # that can see each other (links.facing, the exhaustive linking's own test) must end
    # up in exactly one cluster link or one root candidate, and no other pair in any.
    _, forest, cl, tracer, off = clusters_of(furnished_room())
    n = cl.n_roots
    stage = link_clusters(cl, forest, *top_pairs(cl), np.full(cl.n_nodes, 60.0), 1.0, tracer, off)
    count = np.zeros((n, n), np.int64)
    for r, s in zip(stage.links.receiver, stage.links.source, strict=True):
        count[np.ix_(node_members(cl, r), node_members(cl, s))] += 1
    np.add.at(count, (stage.root_receiver, stage.root_source), 1)
    rr, ss = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    sees = np.zeros((n, n), bool)
    off_diag = rr != ss
    sees[off_diag] = facing(forest, rr[off_diag], ss[off_diag], off)
    np.testing.assert_array_equal(count, sees.astype(np.int64))
    # and far-apart groups link once: fewer links and candidates than root pairs
    # (observed 45 % in this small room at 1 lm/m², where most pairs are near ones)
    assert len(stage.links) + len(stage.root_receiver) < 0.5 * sees.sum()


def test_chunked_linking_equals_unchunked():
    # Memory is bounded by the block of candidate pairs evaluated at once; the links must
    # not depend on it (each pair's shadow rays are seeded by the pair itself).
    _, forest, cl, tracer, off = clusters_of(furnished_room())
    b = np.full(cl.n_nodes, 60.0)
    whole = link_clusters(cl, forest, *top_pairs(cl), b, 1.0, tracer, off)
    small = link_clusters(cl, forest, *top_pairs(cl), b, 1.0, tracer, off, block=97)

    def table(stage):
        L = stage.links
        order = np.lexsort((L.source, L.receiver))
        roots = np.lexsort((stage.root_source, stage.root_receiver))
        return (
            L.receiver[order],
            L.source[order],
            L.form_factor[order],
            stage.root_receiver[roots],
            stage.root_source[roots],
        )

    for x, y in zip(table(whole), table(small), strict=True):
        np.testing.assert_array_equal(x, y)
    assert (whole.links.form_factor < whole.links.unoccluded).any()  # some rays were blocked


def parallel_squares(side_m: float, gap_m: float, occluder: tuple[float, float] | None = None):
    """Two directly opposed side × side squares gap apart (the floor facing up, a ceiling
    facing down), and optionally a 0.4 m square plate at half height centred at (x, y)."""
    surfaces = [
        {"name": "low", "material": "m", "vertices": [[0, 0, 0], [side_m, 0, 0], [side_m, side_m, 0], [0, side_m, 0]]},
        {"name": "high", "material": "m", "vertices": [[0, 0, gap_m], [0, side_m, gap_m], [side_m, side_m, gap_m], [side_m, 0, gap_m]]},
    ]  # fmt: skip
    if occluder is not None:
        x, y = occluder
        z = gap_m / 2
        surfaces.append(
            {"name": "plate", "material": "m", "two_sided": True,
             "vertices": [[x - 0.2, y - 0.2, z], [x + 0.2, y - 0.2, z], [x + 0.2, y + 0.2, z], [x - 0.2, y + 0.2, z]]}
        )  # fmt: skip
    return load_scene({"materials": {"m": {"reflectance": 0.5}}, "surfaces": surfaces})


def howell_parallel_rectangles(a_m: float, b_m: float, c_m: float) -> float:
    """Form factor between directly opposed parallel a × b rectangles c apart (Howell's
    catalogue C-11; Siegel & Howell, Thermal Radiation Heat Transfer, appendix C)."""
    x, y = a_m / c_m, b_m / c_m
    return (
        2
        / (np.pi * x * y)
        * (
            np.log(np.sqrt((1 + x * x) * (1 + y * y) / (1 + x * x + y * y)))
            + x * np.sqrt(1 + y * y) * np.arctan(x / np.sqrt(1 + y * y))
            + y * np.sqrt(1 + x * x) * np.arctan(y / np.sqrt(1 + x * x))
            - x * np.arctan(x)
            - y * np.arctan(y)
        )
    )


def test_cluster_link_form_factor_against_howell():
    # Two 2 × 2 m squares 10 m apart are well separated (10 > 3 × (1.41 + 1.41)): they
    # link once, top to top, by the kernel on their four quadrants. Howell C-11 gives
    # F = 0.012404; the kernel's midpoint rule on 1 m quadrants at 10 m errs by
    # O((r/d)²): observed +0.64 % (the point-to-point kernel overestimates for facing
    # parallel cells).
    scene = parallel_squares(2.0, 10.0)
    _, forest, cl, tracer, off = clusters_of(scene)
    stage = link_clusters(cl, forest, *top_pairs(cl), np.full(cl.n_nodes, 1.0), 1e9, tracer, off)
    truth = howell_parallel_rectangles(2.0, 2.0, 10.0)
    assert len(stage.links) == 2 and len(stage.root_receiver) == 0  # one link each way
    np.testing.assert_allclose(stage.links.form_factor, truth, rtol=1e-2)
    assert (stage.links.form_factor > truth).all()
    # the shaft between them is clear: no shadow rays were cast
    assert tracer.rays_cast == 0
    # 2 m apart they are not separated: the tops split, the nearest root pairs go on to
    # the contour path
    _, forest, cl, tracer, off = clusters_of(parallel_squares(2.0, 2.0))
    stage = link_clusters(cl, forest, *top_pairs(cl), np.full(cl.n_nodes, 1.0), 1e9, tracer, off)
    assert len(stage.root_receiver) > 0 and not np.isin(stage.links.receiver, cl.tops).any()


def test_shaft_clear_sees_an_occluder_between_and_not_beside():
    # A 0.4 m plate half way between two 2 × 2 m squares 4 m apart stands in the shaft of
    # the two whole squares; moved 5 m aside it stands in no shaft between them.
    for where, clear in (((1.0, 1.0), False), ((6.0, 1.0), True)):
        _, _, cl, _, off = clusters_of(parallel_squares(2.0, 4.0, where))
        a, b = cl.tops[0], cl.tops[1]
        got = shaft_clear(
            cl,
            cl.lo_m[[a]],
            cl.hi_m[[a]],
            cl.lo_m[[b]],
            cl.hi_m[[b]],
            (cl.surface[[a]], cl.surface[[b]]),
            off,
        )
        assert bool(got[0]) is clear, where
    # a slanted shaft: 1 m squares at (0, 0, 0) and (4, 4, 4), a plate inside the box of
    # the two (at (3.8, 0.6, 1.9)) but far off the line between them: the coordinate axes
    # do not separate it, a cross axis of that line does
    scene = load_scene(
        {
            "materials": {"m": {"reflectance": 0.5}},
            "surfaces": [
                {"name": "low", "material": "m", "vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]},
                {"name": "high", "material": "m", "vertices": [[4, 4, 4], [4, 5, 4], [5, 5, 4], [5, 4, 4]]},
                {"name": "plate", "material": "m", "two_sided": True,
                 "vertices": [[3.6, 0.4, 1.9], [4.0, 0.4, 1.9], [4.0, 0.8, 1.9], [3.6, 0.8, 1.9]]},
            ],
        }
    )  # fmt: skip
    _, _, cl, _, off = clusters_of(scene, 1.0)
    a, b = cl.tops[0], cl.tops[1]
    own = (cl.surface[[a]], cl.surface[[b]])
    assert shaft_clear(cl, cl.lo_m[[a]], cl.hi_m[[a]], cl.lo_m[[b]], cl.hi_m[[b]], own, off)[0]


def test_gather_operator_equals_the_links_expanded_to_roots(both_linkings):
    # HierarchyGather reads a cluster's exitance as its roots' area-weighted mean and
    # lights all its roots: the same as links between every root pair of the two ends,
    # F_rs = F_RS A_s / A_S, gathered as an ordinary (e, e) matrix.
    _, _, sol = both_linkings
    cl, f = sol.clusters, sol.forest
    n = cl.n_roots
    dense = np.zeros((f.n, f.n))
    np.add.at(dense, (sol.links.receiver, sol.links.source), sol.links.form_factor)
    L = sol.cluster_links
    for r, s, ff in zip(L.receiver, L.source, L.form_factor, strict=True):
        mr, ms = node_members(cl, r), node_members(cl, s)
        dense[np.ix_(mr, ms)] += ff * f.area_m2[ms] / f.area_m2[ms].sum()
    b = np.random.default_rng(5).random(f.n)
    np.testing.assert_allclose(sol.gather() @ b, dense @ b, rtol=1e-10, atol=1e-12)
    assert n < f.n and len(L) > 0


@pytest.fixture(scope="module")
def both_linkings():
    scene = furnished_room()
    st = HierarchySettings(
        mesh="adaptive", root_size_m=ROOT_M, max_level=3, direct_tolerance=0.5, link_tolerance=0.5 / 25
    )
    exhaustive = hierarchical_radiosity(scene, dataclasses.replace(st, clusters=False))
    clustered = hierarchical_radiosity(scene, st)
    return scene, exhaustive, clustered


def sensor_lx(scene, sol, clusters):
    pts, nrm, _ = stacked_sensors(sensor_layouts(scene))
    tracer = RayTracer(sol.patches.vertices_m, sol.patches.triangles)
    off = ray_offset_m(sol.patches.diagonal_m)
    b = element_exitance_lm_m2(sol.forest, sol.leaves, sol.exitance_lm_m2)
    tol = sol.oracle["direct_tolerance_lx"] / 100
    indirect, _ = gathered_indirect_lx(
        sol.forest, b, pts, nrm, tracer, off, tol, sol.clusters if clusters else None
    )
    from engine.hierarchical.direct import direct_at_points_lx

    return direct_at_points_lx(scene_sources(scene), pts, nrm, tracer, off) + indirect


def test_clustered_linking_matches_the_exhaustive_linking(both_linkings):
    # The pipeline's settings (mesh_tolerance 0.5) on a furnished room: the clustered
    # linking against every root pair linked. Observed: 56 550 element links and 58 616
    # cluster links against 229 626 element links (2.6 s against 5.9 s on a loaded
    # machine); the workplane and desk sensors (E0 at the point + gathered indirect, as
    # the pipeline reads them) within 0.12 % worst, 0.07 % rms of the exhaustive run's
    # (mean −0.07 %); every surface's reflected flux within 0.46 % (the desk panels; the
    # room's surfaces within 0.11 %); the reflected flux arrives within −0.40 % (the
    # exhaustive linking −0.45 %).
    scene, exhaustive, clustered = both_linkings
    assert clustered.clusters is not None and exhaustive.clusters is None
    assert len(clustered.links) < 0.3 * len(exhaustive.links)
    ex = sensor_lx(scene, exhaustive, clusters=False)
    cl = sensor_lx(scene, clustered, clusters=True)
    err = np.abs(cl - ex) / ex.mean()
    assert err.max() < 5e-3 and np.sqrt(np.mean(err**2)) < 2e-3
    for sol in (exhaustive, clustered):
        a = sol.leaf_area_m2
        assert abs(a @ sol.indirect_lx / (a @ sol.exitance_lm_m2) - 1) < 1e-2
    names = clustered.patches.elements

    def flux(sol):
        el = sol.patches.element[sol.forest.root_patch[sol.leaves]]
        return np.bincount(el, sol.leaf_area_m2 * sol.exitance_lm_m2, len(names))

    np.testing.assert_allclose(flux(clustered), flux(exhaustive), rtol=1e-2)


def test_sensor_clusters_match_the_root_start(both_linkings):
    # Sensors gather through the cluster tree first (point_cluster_stage); on the same
    # solution that must agree with starting from every root. Observed within 0.04 %.
    scene, _, clustered = both_linkings
    from_roots = sensor_lx(scene, clustered, clusters=False)
    from_tops = sensor_lx(scene, clustered, clusters=True)
    err = np.abs(from_tops - from_roots) / from_roots.mean()
    assert err.max() < 3e-3
