"""Geometry -> patches: cut apertures and holes out of surfaces, mesh into patches.

Each scene surface and each aperture is an *element*. Its polygon (minus cut-outs) is laid
over a tensor grid whose lines pass through every vertex of the polygon and its cut-outs,
subdivided so no cell side exceeds the patch size; each grid cell clipped to the polygon is
one patch (rectangles for rectangular walls, clipped pieces along slanted edges), meshed
into triangles for ray tracing. Two-sided elements give two patches per piece, one per side,
sharing the triangles.

Nothing here depends on materials or light sources, so a PatchSet can be reused whenever
only those change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
import trimesh

from .geometry import PlaneFrame, plane_frame, polygon_2d
from .scene import Scene
from .tolerances import TOL


@dataclass(frozen=True)
class Element:
    """A scene surface or aperture, as the patch set knows it."""

    name: str
    material: str
    kind: str  # "surface" | "aperture"
    surface_index: int  # index into scene.surfaces (the parent, for an aperture)
    two_sided: bool
    frame: PlaneFrame
    area_m2: float  # after cut-outs


@dataclass(frozen=True)
class PatchSet:
    """Flat patches and the triangles that make them up.

    n patches, t triangles, v vertices:

    vertices_m : (v, 3) float   mesh vertices [m]
    triangles : (t, 3) int64    vertex indices, wound so the right-hand rule gives the front
    triangle_front_patch : (t,) int64   patch on each triangle's front side
    triangle_back_patch : (t,) int64    patch on its back side, -1 if one-sided (black)
    triangle_area_m2 : (t,) float
    centroid_m : (n, 3) float   area-weighted centroid [m]
    normal : (n, 3) float       unit normal of the patch's emitting side
    area_m2 : (n,) float
    element : (n,) int64        index into ``elements``
    side : (n,) int8            +1 front side of its triangles, -1 back side
    patch_triangle_ptr : (n + 1,) int64  CSR pointers into ``patch_triangles``
    patch_triangles : (m,) int64         the triangles of each patch
    elements : tuple[Element, ...]
    """

    vertices_m: np.ndarray
    triangles: np.ndarray
    triangle_front_patch: np.ndarray
    triangle_back_patch: np.ndarray
    triangle_area_m2: np.ndarray
    centroid_m: np.ndarray
    normal: np.ndarray
    area_m2: np.ndarray
    element: np.ndarray
    side: np.ndarray
    patch_triangle_ptr: np.ndarray
    patch_triangles: np.ndarray
    elements: tuple[Element, ...]

    @property
    def n_patches(self) -> int:
        return len(self.area_m2)

    @property
    def bounds_m(self) -> np.ndarray:
        """(2, 3) bounding box [m]."""
        return np.stack([self.vertices_m.min(axis=0), self.vertices_m.max(axis=0)])

    @property
    def diagonal_m(self) -> float:
        """Bounding-box diagonal [m]."""
        return float(np.linalg.norm(np.ptp(self.vertices_m, axis=0)))

    def element_index(self, name: str) -> int:
        for k, e in enumerate(self.elements):
            if e.name == name:
                return k
        raise KeyError(name)


VERTEX_LINES_PER_CELL = 2
"""Grid lines through vertices allowed per patch size of an element's extent [-].

Lines through every vertex keep rectangular rooms' patches rectangular; a polygon with
thousands of vertices (a curved floor) would otherwise draw a line through each, and
the grid would have (vertices)² cells. A polygon with more distinct vertex coordinates
than ``VERTEX_LINES_PER_CELL × extent / size + VERTEX_LINES_SLACK`` along an axis gets a
uniform grid along it instead, so the cell count is bounded by the extent, never by the
vertex count."""

VERTEX_LINES_SLACK = 8


def grid_lines(values: np.ndarray, lo: float, hi: float, size_m: float) -> np.ndarray:
    """Grid lines [m] through the vertex coordinates ``values`` in [lo, hi], subdivided to
    spacing <= size_m: at most (VERTEX_LINES_PER_CELL + 1) ⌈(hi − lo) / size_m⌉
    + VERTEX_LINES_SLACK + 1 lines, whatever the number of vertices."""
    marks = np.unique(np.clip(np.round(values, 9), lo, hi))
    marks = np.unique(np.concatenate([[lo, hi], marks]))
    # merge marks closer than a small fraction of the cell size (rounding noise)
    keep = np.concatenate([[True], np.diff(marks) > 1e-6 * max(size_m, 1e-9)])
    marks = marks[keep]
    budget = VERTEX_LINES_PER_CELL * int(np.ceil((hi - lo) / size_m)) + VERTEX_LINES_SLACK
    if len(marks) > budget:
        marks = np.array([lo, hi], dtype=float)
    a, b = marks[:-1], marks[1:]
    k = np.maximum(1, np.ceil((b - a) / size_m - 1e-9).astype(np.int64))
    interval = np.repeat(np.arange(len(k)), k)
    j = np.arange(len(interval)) - np.repeat(np.cumsum(k) - k, k) + 1
    step = (b - a) / k
    # as np.linspace(a, b, k + 1)[1:] per interval, the end point exact
    inner = j * step[interval] + a[interval]
    return np.concatenate([marks[:1], np.where(j == k[interval], b[interval], inner)])


def grid_cells(
    poly2d: shapely.Geometry, vertex_coords: np.ndarray, size_m: float
) -> tuple[np.ndarray, np.ndarray, list]:
    """Clip a vertex-aligned tensor grid of cells <= size_m to a 2-D polygon, keeping the
    cells wholly inside it as rectangles (no clipping, no shapely objects).

    Returns, for the p pieces in row-major order (as ``grid_pieces``): is_box (p,) bool, a
    cell wholly inside; boxes (b, 4) [m] their (x0, y0, x1, y1), in order; others: the
    other pieces (clipped cells, each part of a cell the polygon splits), shapely Polygons
    in order.
    """
    xmin, ymin, xmax, ymax = poly2d.bounds
    xs = grid_lines(vertex_coords[:, 0], xmin, xmax, size_m)
    ys = grid_lines(vertex_coords[:, 1], ymin, ymax, size_m)
    x0, y0 = (a.ravel() for a in np.meshgrid(xs[:-1], ys[:-1]))
    x1, y1 = (a.ravel() for a in np.meshgrid(xs[1:], ys[1:]))
    cells = shapely.box(x0, y0, x1, y1)
    cell_area = (x1 - x0) * (y1 - y0)
    shapely.prepare(poly2d)
    inside = shapely.contains_properly(poly2d, cells)
    todo = np.flatnonzero(~inside & shapely.intersects(poly2d, cells))
    # pieces of the clipped cells, each with the cell it came from
    parts, part_cell = [], []
    for c, piece in zip(todo, shapely.intersection(cells[todo], poly2d), strict=True):
        for part in getattr(piece, "geoms", [piece]):
            if isinstance(part, shapely.Polygon) and part.area > TOL.min_patch_area_rel * cell_area[c]:
                parts.append(part)
                part_cell.append(c)
    box_cells = np.flatnonzero(inside)
    cell_of = np.concatenate([box_cells, np.asarray(part_cell, dtype=np.int64)])
    is_box = np.concatenate([np.ones(len(box_cells), bool), np.zeros(len(parts), bool)])
    order = np.argsort(cell_of, kind="stable")  # row-major; a cell's parts in their order
    boxes = np.stack([x0, y0, x1, y1], axis=1)[box_cells]
    return is_box[order], boxes, parts


def grid_pieces(poly2d: shapely.Geometry, vertex_coords: np.ndarray, size_m: float) -> list:
    """Clip a vertex-aligned tensor grid of cells <= size_m to a 2-D polygon.

    Returns a list of shapely Polygons (each a patch), in row-major order.
    """
    is_box, boxes, others = grid_cells(poly2d, vertex_coords, size_m)
    box_polys = iter(shapely.box(*boxes.T)) if len(boxes) else iter(())
    other_polys = iter(others)
    return [next(box_polys) if b else next(other_polys) for b in is_box]


BOX_XY = ((2, 1), (2, 3), (0, 3), (0, 1))
"""Corners of a cell (x0, y0, x1, y1) as ``triangulate_piece`` lists them for its
rectangle: shapely's counter-clockwise box from (x1, y0)."""
QUAD_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def _rectangles(pieces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which pieces (shapely Polygons (m,)) ``triangulate_piece`` takes as rectangles (one
    ring of four corners filling its envelope, once oriented), and those rectangles'
    corners (r, 4, 2) in its order; the same tests, on all pieces at once."""
    if len(pieces) == 0:
        return np.zeros(0, bool), np.zeros((0, 4, 2))
    oriented = shapely.orient_polygons(pieces) if hasattr(shapely, "orient_polygons") else pieces
    ring = shapely.get_exterior_ring(oriented)
    rect = (
        (shapely.get_num_interior_rings(oriented) == 0)
        & (shapely.get_num_coordinates(ring) == 5)
        & np.isclose(shapely.area(oriented), shapely.area(shapely.envelope(oriented)))
    )
    return rect, shapely.get_coordinates(ring[rect]).reshape(-1, 5, 2)[:, :4]


def mesh_pieces(poly2d: shapely.Geometry, vertex_coords: np.ndarray, size_m: float):
    """``grid_pieces`` meshed as ``triangulate_piece`` meshes each, all at once: cells
    wholly inside the polygon and rectangular clipped pieces (nearly all of them) as
    arrays, four corners and two triangles sharing the diagonal 0–2 (re-wound
    counter-clockwise, degenerate ones dropped, as ``ccw_triangles``); only the other
    pieces are triangulated one by one. Pieces with no triangle are dropped.

    returns xy (v, 2) [m], triangles (t, 3) int64 (indices into xy, counter-clockwise),
    triangles per piece (p,) int64 — a piece's vertices and triangles contiguous, pieces
    in row-major order
    """
    is_box, boxes, others = grid_cells(poly2d, vertex_coords, size_m)
    rect, rect_xy = _rectangles(np.asarray(others, dtype=object))
    quad = is_box.copy()  # pieces meshed as four corners
    quad[np.flatnonzero(~is_box)[rect]] = True
    corners = np.empty((len(is_box), 4, 2))
    corners[is_box] = boxes[:, BOX_XY]
    corners[np.flatnonzero(~is_box)[rect]] = rect_xy
    corners = corners[quad]
    a = corners[:, QUAD_TRIANGLES]  # (q, 2, 3, 2)
    e1, e2 = a[:, :, 1] - a[:, :, 0], a[:, :, 2] - a[:, :, 0]
    signed = e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0]  # (q, 2)
    quad_tri = np.where((signed < 0)[..., None], QUAD_TRIANGLES[:, [0, 2, 1]], QUAD_TRIANGLES)
    quad_keep = np.abs(signed) > 0
    meshed = [triangulate_piece(piece) for piece, r in zip(others, rect, strict=True) if not r]
    nv = np.full(len(is_box), 4, dtype=np.int64)
    nt = np.zeros(len(is_box), dtype=np.int64)
    nt[quad] = quad_keep.sum(axis=1)
    nv[~quad] = [len(xy) for xy, _ in meshed]
    nt[~quad] = [len(tri) for _, tri in meshed]
    keep = nt > 0
    nv, nt = np.where(keep, nv, 0), np.where(keep, nt, 0)
    v_off, t_off = np.cumsum(nv) - nv, np.cumsum(nt) - nt
    xy = np.empty((int(nv.sum()), 2))
    tri = np.empty((int(nt.sum()), 3), dtype=np.int64)
    q = np.flatnonzero(quad)
    xy[(v_off[q, None] + np.arange(4)).ravel()] = corners.reshape(-1, 2)
    slot = t_off[q, None] + np.cumsum(quad_keep, axis=1) - 1  # kept triangles in order
    tri[slot[quad_keep]] = (quad_tri + v_off[q, None, None])[quad_keep]
    for p, (pxy, ptri) in zip(np.flatnonzero(~quad), meshed, strict=True):
        if len(ptri):
            xy[v_off[p] : v_off[p] + len(pxy)] = pxy
            tri[t_off[p] : t_off[p] + len(ptri)] = ptri + v_off[p]
    return xy, tri, nt[keep]


def _on_line(values: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """(k,) bool: each value lies on one of the sorted grid lines (to rounding)."""
    i = np.clip(np.searchsorted(lines, values), 1, len(lines) - 1)
    near = np.minimum(np.abs(values - lines[i - 1]), np.abs(values - lines[i]))
    return near <= 1e-9 * max(1.0, float(np.abs(lines).max()))


def _boundary_cells(ring: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> int:
    """Grid cells a closed ring passes through: each grid line it crosses enters a new
    cell (at least one cell per ring); an edge running along a grid line passes through
    none. ring: (v, 2)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    kx = np.abs(np.searchsorted(xs, b[:, 0]) - np.searchsorted(xs, a[:, 0]))
    ky = np.abs(np.searchsorted(ys, b[:, 1]) - np.searchsorted(ys, a[:, 1]))
    along = ((a[:, 0] == b[:, 0]) & _on_line(a[:, 0], xs)) | ((a[:, 1] == b[:, 1]) & _on_line(a[:, 1], ys))
    return max(1, int(np.where(along, 0, kx + ky).sum()))


def estimate_grid_patches(
    outer_2d: np.ndarray, cutouts_2d: list[np.ndarray], area_m2: float, size_m: float
) -> int:
    """Patches ``grid_pieces`` makes of one element, estimated from its grid alone.

    The grid is the patcher's own (``grid_lines``); cells inside the polygon are counted
    by area (area × cells / bounding-box area), and every cell an edge passes through adds
    one (``_boundary_cells``). O(v log v) for v vertices, no clipping.

    outer_2d : (v, 2) [m]; cutouts_2d : list of (w, 2) [m] in the same frame.
    """
    coords = np.concatenate([outer_2d, *cutouts_2d]) if cutouts_2d else outer_2d
    lo, hi = outer_2d.min(axis=0), outer_2d.max(axis=0)
    xs = grid_lines(coords[:, 0], lo[0], hi[0], size_m)
    ys = grid_lines(coords[:, 1], lo[1], hi[1], size_m)
    box_m2 = float(np.prod(hi - lo))
    cells = (len(xs) - 1) * (len(ys) - 1)
    interior = cells * min(1.0, area_m2 / box_m2) if box_m2 > 0 else 0.0
    boundary = sum(_boundary_cells(ring, xs, ys) for ring in [outer_2d, *cutouts_2d])
    return int(np.ceil(interior)) + boundary


def triangulate_piece(piece: shapely.Polygon) -> tuple[np.ndarray, np.ndarray]:
    """(k, 2) vertices and (m, 3) counter-clockwise, non-degenerate triangles of a 2-D
    polygon (a rectangle becomes two triangles sharing the diagonal 0–2)."""
    piece = shapely.orient_polygons(piece) if hasattr(shapely, "orient_polygons") else piece
    if (
        len(piece.interiors) == 0
        and len(piece.exterior.coords) == 5
        and np.isclose(piece.area, shapely.envelope(piece).area)
    ):
        xy = np.asarray(piece.exterior.coords)[:4]
        return xy, ccw_triangles(xy, np.array([[0, 1, 2], [0, 2, 3]]))
    xy, tri = trimesh.creation.triangulate_polygon(piece, engine="earcut")
    xy = np.asarray(xy, dtype=float)
    return xy, ccw_triangles(xy, np.asarray(tri, dtype=np.int64))


def ccw_triangles(xy: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Triangles (m, 3) re-wound counter-clockwise in the plane (front = the frame's
    normal), degenerate ones dropped."""
    a = xy[tri]
    e1, e2 = a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]
    signed = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return np.where((signed < 0)[:, None], tri[:, [0, 2, 1]], tri)[np.abs(signed) > 0]


def build_patches(scene: Scene, patch_size_m: float) -> PatchSet:
    """Mesh every surface (with its cut-outs) and aperture into patches no larger than
    ``patch_size_m`` on a side.

    Patches come element by element (surfaces in scene order, each followed by its
    apertures), pieces in row-major order within an element, a two-sided piece's front
    patch then its back; each piece's vertices and triangles are contiguous, in the same
    order. Built with arrays per element (``mesh_pieces``), not per piece.
    """
    verts: list[np.ndarray] = []
    tris: list[np.ndarray] = []
    tri_front: list[np.ndarray] = []
    tri_back: list[np.ndarray] = []
    patch_normal: list[np.ndarray] = []
    patch_element: list[np.ndarray] = []
    patch_side: list[np.ndarray] = []
    patch_ntri: list[np.ndarray] = []  # triangles of each patch
    patch_tri0: list[np.ndarray] = []  # its first triangle (a piece's are contiguous)
    elements: list[Element] = []
    n_verts = n_tris = n_patches = 0

    def add_element(name, material, kind, surface_index, two_sided, outer, cutouts):
        nonlocal n_verts, n_tris, n_patches
        outer = np.asarray(outer, dtype=float)
        frame = plane_frame(outer)
        poly = polygon_2d(frame, outer, [np.asarray(c, dtype=float) for c in cutouts])
        if poly.is_empty or poly.area <= TOL.min_area_m2:
            return
        e = len(elements)
        elements.append(Element(name, material, kind, surface_index, two_sided, frame, poly.area))
        coords = np.concatenate([frame.to_2d(outer)] + [frame.to_2d(np.asarray(c)) for c in cutouts])
        xy, tri, nt = mesh_pieces(poly, coords, patch_size_m)
        if len(nt) == 0:
            return
        sides = 2 if two_sided else 1
        first = n_tris + np.cumsum(nt) - nt  # each piece's first triangle
        front = n_patches + sides * np.arange(len(nt))  # each piece's front patch
        verts.append(frame.to_3d(xy))
        tris.append(tri + n_verts)
        tri_front.append(np.repeat(front, nt))
        tri_back.append(np.repeat(front + 1, nt) if two_sided else np.full(len(tri), -1))
        side = np.array([1, -1][:sides])
        patch_side.append(np.tile(side, len(nt)))
        patch_normal.append(np.repeat(side[None, :], len(nt), axis=0).reshape(-1, 1) * frame.normal)
        patch_element.append(np.full(sides * len(nt), e))
        patch_ntri.append(np.repeat(nt, sides))
        patch_tri0.append(np.repeat(first, sides))
        n_verts += len(xy)
        n_tris += len(tri)
        n_patches += sides * len(nt)

    for k, s in enumerate(scene.surfaces):
        cut = [a.vertices for a in s.apertures] + [h.vertices for h in s.holes]
        add_element(s.name, s.material, "surface", k, s.two_sided, s.vertices, cut)
        for a in s.apertures:
            add_element(a.name, a.material, "aperture", k, s.two_sided, a.vertices, [])

    if not tris:
        from .errors import GeometryError

        raise GeometryError("the scene has no surface area left after cutting openings")
    vertices = np.concatenate(verts)
    triangles = np.concatenate(tris)
    p = vertices[triangles]
    tri_area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    tri_centroid = p.mean(axis=1)
    counts = np.concatenate(patch_ntri)
    ptr = np.concatenate([[0], np.cumsum(counts)])
    patch_of_entry = np.repeat(np.arange(len(counts)), counts)
    flat = (
        np.repeat(np.concatenate(patch_tri0), counts) + np.arange(len(patch_of_entry)) - ptr[patch_of_entry]
    )
    area = np.bincount(patch_of_entry, weights=tri_area[flat], minlength=len(counts))
    centroid = (
        np.stack(
            [np.bincount(patch_of_entry, weights=tri_area[flat] * tri_centroid[flat, d]) for d in range(3)],
            axis=1,
        )
        / area[:, None]
    )
    return PatchSet(
        vertices_m=vertices,
        triangles=triangles.astype(np.int64),
        triangle_front_patch=np.concatenate(tri_front).astype(np.int64),
        triangle_back_patch=np.concatenate(tri_back).astype(np.int64),
        triangle_area_m2=tri_area,
        centroid_m=centroid,
        normal=np.concatenate(patch_normal).astype(float),
        area_m2=area,
        element=np.concatenate(patch_element).astype(np.int64),
        side=np.concatenate(patch_side).astype(np.int8),
        patch_triangle_ptr=ptr.astype(np.int64),
        patch_triangles=flat.astype(np.int64),
        elements=tuple(elements),
    )
