"""The patch builder's arrays per element (issue 13, "Large scenes") against the general
path, piece by piece (``grid_pieces`` then ``triangulate_piece``), and analytic counts
and areas."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from engine.patches import build_patches, grid_lines, grid_pieces, mesh_pieces, triangulate_piece
from engine.rooms import box_surfaces, desk_surfaces, sidelit_office
from engine.scene import load_scene
from engine.tolerances import TOL
from tests.conftest import scene_dict

POLYGONS = {
    # a wall with a window cut out (cells inside, cells on the cut-out's edges)
    "wall with window": shapely.Polygon(
        [(0, 0), (4.0, 0), (4.0, 2.7), (0, 2.7)], [[(1.0, 0.9), (3.1, 0.9), (3.1, 2.2), (1.0, 2.2)]]
    ),
    # an L (a reflex corner), a trapezoid (slanted edges: clipped triangles and
    # quadrilaterals) and a 40-gon (a round floor: every border piece clipped)
    "L": shapely.Polygon([(0, 0), (5, 0), (5, 2), (2, 2), (2, 4), (0, 4)]),
    "trapezoid": shapely.Polygon([(0, 0), (6, 0), (4.5, 3), (1.2, 3)]),
    "40-gon": shapely.Point(2.0, 2.0).buffer(1.9, quad_segs=10),
}


@pytest.mark.parametrize("name", list(POLYGONS))
@pytest.mark.parametrize("size_m", [0.23, 0.5])
def test_grid_pieces_are_every_cell_clipped_in_row_major_order(name, size_m):
    # the plain construction: each cell of the grid intersected with the polygon, its
    # polygonal parts kept (above the sliver threshold), rows of cells bottom to top
    poly = POLYGONS[name]
    coords = shapely.get_coordinates(poly)
    x0, y0, x1, y1 = poly.bounds
    xs, ys = grid_lines(coords[:, 0], x0, x1, size_m), grid_lines(coords[:, 1], y0, y1, size_m)
    ref = []
    for j in range(len(ys) - 1):
        for i in range(len(xs) - 1):
            cell = shapely.box(xs[i], ys[j], xs[i + 1], ys[j + 1])
            piece = cell.intersection(poly)
            for part in getattr(piece, "geoms", [piece]):
                if isinstance(part, shapely.Polygon) and part.area > TOL.min_patch_area_rel * cell.area:
                    ref.append(part)
    got = grid_pieces(poly, coords, size_m)
    assert len(got) == len(ref)
    assert all(g.equals(r) for g, r in zip(got, ref, strict=True))


@pytest.mark.parametrize("name", list(POLYGONS))
@pytest.mark.parametrize("size_m", [0.23, 0.5])
def test_mesh_pieces_is_each_piece_triangulated_in_order(name, size_m):
    poly = POLYGONS[name]
    coords = shapely.get_coordinates(poly)
    xy, tri, nt = mesh_pieces(poly, coords, size_m)
    ref_xy, ref_tri, ref_nt, n_verts = [], [], [], 0
    for piece in grid_pieces(poly, coords, size_m):
        pxy, ptri = triangulate_piece(piece)
        if len(ptri) == 0:
            continue
        ref_xy.append(pxy)
        ref_tri.append(ptri + n_verts)
        ref_nt.append(len(ptri))
        n_verts += len(pxy)
    np.testing.assert_array_equal(xy, np.concatenate(ref_xy))
    np.testing.assert_array_equal(tri, np.concatenate(ref_tri))
    np.testing.assert_array_equal(nt, ref_nt)
    # the triangles tile the polygon: their areas add up to its area (to rounding), and all
    # are counter-clockwise
    e1, e2 = xy[tri[:, 1]] - xy[tri[:, 0]], xy[tri[:, 2]] - xy[tri[:, 0]]
    signed = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert (signed > 0).all()
    assert signed.sum() == pytest.approx(poly.area, rel=1e-12)


def test_box_room_counts_areas_and_sides():
    # 4 × 5 × 3 m at 0.5 m: floor and ceiling 8 × 10 cells, the 4 m walls 8 × 6, the 5 m
    # walls 10 × 6; a two-sided 1.6 × 0.8 desk top 4 × 2 cells, a patch per side each
    surfaces = box_surfaces(4.0, 5.0, 3.0) + desk_surfaces("desk", 1.0, 1.0)
    scene = load_scene(
        scene_dict(surfaces, materials={"wall": {"reflectance": 0.5}, "desk": {"reflectance": 0.3}})
    )
    ps = build_patches(scene, 0.5)
    per = np.bincount(ps.element, minlength=len(ps.elements))
    expected = {
        "floor": 80,
        "ceiling": 80,
        "south wall": 48,
        "north wall": 48,
        "west wall": 60,
        "east wall": 60,
    }
    expected |= {"desk top": 2 * 8, "desk panel": 2 * 4 * 2}  # 0.7 m tall panel: 2 rows
    assert {e.name: int(n) for e, n in zip(ps.elements, per, strict=True)} == expected
    areas = np.bincount(ps.element, weights=ps.area_m2)
    np.testing.assert_allclose(areas[:6], [20, 20, 12, 12, 15, 15], rtol=1e-12)
    np.testing.assert_allclose(areas[6:], [2 * 1.6 * 0.8, 2 * 1.6 * 0.7], rtol=1e-12)
    top = np.flatnonzero(ps.element == ps.element_index("desk top"))
    front, back = top[::2], top[1::2]
    assert (ps.side[front] == 1).all() and (ps.side[back] == -1).all()
    np.testing.assert_array_equal(ps.normal[back], -ps.normal[front])
    ptr, tris = ps.patch_triangle_ptr, ps.patch_triangles
    for f, b in zip(front, back, strict=True):  # the two sides share their triangles
        np.testing.assert_array_equal(tris[ptr[f] : ptr[f + 1]], tris[ptr[b] : ptr[b + 1]])
        assert (ps.triangle_front_patch[tris[ptr[f] : ptr[f + 1]]] == f).all()
        assert (ps.triangle_back_patch[tris[ptr[f] : ptr[f + 1]]] == b).all()


def test_sidelit_office_element_areas_and_patch_order():
    # every element's patches cover exactly its area after cut-outs (the windows), each
    # patch is the area of its triangles, and patches run element by element
    scene = load_scene(sidelit_office())
    ps = build_patches(scene, scene.settings.resolved().patch_size_m)
    areas = np.bincount(ps.element, weights=ps.area_m2, minlength=len(ps.elements))
    sides = np.array([2 if e.two_sided else 1 for e in ps.elements])
    np.testing.assert_allclose(areas, sides * np.array([e.area_m2 for e in ps.elements]), rtol=1e-12)
    assert (np.diff(ps.element) >= 0).all()
    owner = np.repeat(np.arange(ps.n_patches), np.diff(ps.patch_triangle_ptr))
    tri_sum = np.bincount(owner, weights=ps.triangle_area_m2[ps.patch_triangles])
    np.testing.assert_allclose(tri_sum, ps.area_m2, rtol=1e-12)
