"""Daylight as light sources: the sky vault, the ground, the sun, through glazing.

Light from the sky reaches a receiver (patch quadrature point or sensor) by two paths,
split so that nothing is counted twice:

(a) **Through openings** — glazing (elements whose material transmits) and holes. Each
    opening is split into cells (its patches; holes on the same grid). From each receiver
    the exact contour-integral form factor F_c of every cell is taken, and the cell
    contributes  π F_c τ L(ω_c)  where ω_c points from the receiver through the cell's
    centroid, L is the sky (or ground) luminance in that direction and τ the product of
    transmittances along a shadow ray. The cell counts only if the shadow ray's first
    crossing of an opening *against its front normal* is the cell itself. No Monte Carlo
    noise: small bright openings (a roof light, a window seen from far) are integrated
    over the source (docs/design.md, "Light through glazing").
(b) **Open sky** — cosine-weighted hemisphere rays (scrambled Sobol', seeded) that leave
    the scene without crossing an opening against its normal (outdoor sensors, exterior
    surfaces, open-sided rooms); they may pass glazing from behind, with its τ.
    E = π · mean(τ L); the per-ray spread gives the noise estimate.

The sun (present only when the sky gives a direct-normal illuminance) is a delta
direction: E = E_dn cos θ τ, with τ the product of transmittances along the shadow ray.
Transmittance follows each material's model (``constant`` or ``fresnel_glass``) at the
ray's incidence on each pane. Light passes glazing along straight rays (specular
transmission); interior light that hits glazing is reflected with ρ and transmitted out
with τ (counted as escaping).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

from .contour import contour_form_factor
from .geometry import plane_frame, polygon_2d
from .glazing import transmittance
from .patches import PatchSet, grid_pieces, triangulate_piece
from .rays import RayTracer, ray_offset_m
from .sampling import Frames, ShiftedSobol
from .scene import Scene
from .sky import SkyDistribution

MAX_CROSSINGS = 8
INFLOW_RAYS = 1024


OPENING_CELL_MIN_M = 0.25  # opening cells are no smaller than this, whatever the patch size


@dataclass(frozen=True)
class DaylightScene:
    """What daylight is traced against: the patches' triangles plus the holes (as fully
    clear panes), and every opening split into cells.

    An *opening* is one side of a transmitting element (aperture or surface) or a hole;
    its cells are a grid, no finer than OPENING_CELL_MIN_M, aligned with its vertices.

    tracer : RayTracer over all triangles (patch triangles first, then hole triangles)
    tri_normal : (t, 3) front normal of each triangle
    tri_tau : (t,) transmittance at normal incidence (1 for holes, 0 for opaque)
    tri_model : (t,) transmission model per triangle ("constant" / "fresnel_glass")
    tri_front_opening, tri_back_opening : (t,) opening entered when a ray crosses the
        triangle against its front (back) normal, -1 if none
    cell_polygons_m : (m, 4, 3) convex pieces of the cells, facing into the room, padded by
        repeating the last vertex; cell_of_polygon : (m,)
    cell_centroid_m (k, 3), cell_area_m2 (k,), cell_normal (k, 3), cell_opening (k,)
    opening_name, opening_tau, opening_model : per opening
    patch_cell : (n,) the cell holding each glazed patch's centroid, -1 for other patches
    tri_side : (t, 2) int32 patch seen from the front / back of each triangle; -2 the black
        back of a one-sided surface; -3 nothing (a hole: rays pass freely)
    """

    tracer: RayTracer
    tri_normal: np.ndarray
    tri_tau: np.ndarray
    tri_model: np.ndarray
    tri_front_opening: np.ndarray
    tri_back_opening: np.ndarray
    cell_polygons_m: np.ndarray
    cell_of_polygon: np.ndarray
    cell_centroid_m: np.ndarray
    cell_area_m2: np.ndarray
    cell_normal: np.ndarray
    cell_opening: np.ndarray
    opening_name: tuple
    opening_tau: np.ndarray
    opening_model: np.ndarray
    patch_cell: np.ndarray
    offset_m: float
    tri_side: np.ndarray | None = None

    @property
    def n_cells(self) -> int:
        return len(self.cell_area_m2)

    @property
    def crossable(self) -> np.ndarray:
        """(t,) bool: triangles light passes (glazing, holes)."""
        return self.tri_tau > 0

    @cached_property
    def tri_model_code(self) -> tuple[tuple[str, ...], np.ndarray]:
        """(model names, (t,) index of each triangle's model in them): integer codes, so
        that rays pick their model without comparing strings."""
        names, code = np.unique(self.tri_model, return_inverse=True)
        return tuple(str(x) for x in names), code.astype(np.int64)

    def tau_at(self, tri: np.ndarray, cos: np.ndarray) -> np.ndarray:
        """Transmittance (m,) [-] of triangles (m,) crossed at incidence cosines (m,)."""
        names, code = self.tri_model_code
        if len(names) == 1:
            return transmittance(self.tri_tau[tri], np.abs(cos), names[0])
        out = np.zeros(len(tri))
        codes = code[tri]
        for k in np.unique(codes):
            sel = codes == k
            out[sel] = transmittance(self.tri_tau[tri[sel]], np.abs(cos[sel]), names[k])
        return out

    @cached_property
    def cell_piece_frames(self) -> tuple[np.ndarray, ...]:
        """Per convex piece of the cells (m,): corner a (m, 3) [m], edges b − a, d − a and
        c − b (m, 3) [m], whether it is a triangle (m,) bool, the parallelogram's area
        |(b − a) × (d − a)| and twice the triangle's (m,) [m²] — what the jittered points
        of ``_jittered_points`` are placed with."""
        pa, pb, pc, pd = (self.cell_polygons_m[:, k] for k in range(4))
        tri = np.all(np.isclose(pc, pd), axis=1)
        quad_a = np.linalg.norm(np.cross(pb - pa, pd - pa), axis=1)
        tri_a = 0.5 * np.linalg.norm(np.cross(pb - pa, pc - pa), axis=1)
        return pa, pb - pa, pd - pa, pc - pb, tri, quad_a, 2.0 * tri_a


def _pieces_3d(frame, pieces) -> tuple[list[np.ndarray], list[int]]:
    """Convex 4-vertex polygons (triangles padded) for 2-D pieces, and the piece of each."""
    polys, owner = [], []
    for c, piece in enumerate(pieces):
        xy, tri = triangulate_piece(piece)
        p3 = frame.to_3d(xy)
        if len(tri) == 2 and len(xy) == 4 and tri[1, 0] == tri[0, 0] and tri[1, 1] == tri[0, 2]:
            polys.append(p3[[tri[0, 0], tri[0, 1], tri[0, 2], tri[1, 2]]])
            owner.append(c)
        else:
            for t in tri:
                polys.append(p3[[t[0], t[1], t[2], t[2]]])
                owner.append(c)
    return polys, owner


def daylight_scene(
    scene: Scene, patches: PatchSet, tau_patch: np.ndarray, size_m: float, tracer: RayTracer | None = None
) -> DaylightScene:
    """Openings (transmitting elements and holes) split into cells, and their tracer.

    ``tracer`` (the patches' own) is reused when the scene has no holes; holes add their
    own clear triangles, so then a tracer over both is built.
    """
    cell_m = max(size_m, OPENING_CELL_MIN_M)
    models = np.array([scene.materials[e.material].transmission_model for e in patches.elements])
    t = len(patches.triangles)
    tri_normal = [patches.normal[patches.triangle_front_patch]]
    tri_tau = [tau_patch[patches.triangle_front_patch]]
    tri_model = [models[patches.element][patches.triangle_front_patch]]
    tri_front = np.full(t, -1)
    tri_back = np.full(t, -1)
    names, taus, kinds = [], [], []
    polys, poly_cell, centroid, area, normal, cell_opening = [], [], [], [], [], []
    patch_cell = np.full(patches.n_patches, -1)
    tri_element = patches.element[patches.triangle_front_patch]

    def add_opening(name, tau, model, frame, poly2d, coords, flip=False):
        o = len(names)
        names.append(name)
        taus.append(tau)
        kinds.append(model)
        pieces = grid_pieces(poly2d, coords, cell_m)
        p3, owner = _pieces_3d(frame, pieces)
        base = len(area)
        for poly, c in zip(p3, owner, strict=True):
            polys.append(poly[::-1] if flip else poly)
            poly_cell.append(base + c)
        for piece in pieces:
            centroid.append(frame.to_3d(np.array([[piece.centroid.x, piece.centroid.y]]))[0])
            area.append(piece.area)
            normal.append(-frame.normal if flip else frame.normal)
            cell_opening.append(o)
        return o, base, pieces

    for k, e in enumerate(patches.elements):
        mat = scene.materials[e.material]
        if mat.transmittance <= 0:
            continue
        surf = scene.surfaces[e.surface_index]
        if e.kind == "aperture":
            outer = np.asarray(next(a.vertices for a in surf.apertures if a.name == e.name), dtype=float)
            cut = []
        else:
            outer = np.asarray(surf.vertices, dtype=float)
            cut = [np.asarray(c.vertices, dtype=float) for c in (*surf.apertures, *surf.holes)]
        poly2d = polygon_2d(e.frame, outer, cut)
        coords = np.concatenate([e.frame.to_2d(outer)] + [e.frame.to_2d(c) for c in cut])
        mine = tri_element == k
        o, base, pieces = add_opening(
            e.name, mat.transmittance, mat.transmission_model, e.frame, poly2d, coords
        )
        tri_front[mine] = o
        front_patches = np.flatnonzero((patches.element == k) & (patches.side > 0))
        pts = shapely.points(e.frame.to_2d(patches.centroid_m[front_patches]))
        patch_cell[front_patches] = base + shapely.STRtree(pieces).query_nearest(pts, all_matches=False)[1]
        if e.two_sided:
            o2, _, _ = add_opening(
                e.name, mat.transmittance, mat.transmission_model, e.frame, poly2d, coords, flip=True
            )
            tri_back[mine] = o2

    vertices = [patches.vertices_m]
    triangles = [patches.triangles]
    n_v = len(patches.vertices_m)
    fronts, backs = [tri_front], [tri_back]
    for s in scene.surfaces:
        frame = plane_frame(np.asarray(s.vertices, dtype=float))
        for j, h in enumerate(s.holes):
            v = np.asarray(h.vertices, dtype=float)
            poly2d = polygon_2d(frame, v)
            o, _, _ = add_opening(
                h.name or f"{s.name} hole {j + 1}", 1.0, "constant", frame, poly2d, frame.to_2d(v)
            )
            xy, tri = triangulate_piece(poly2d)
            vertices.append(frame.to_3d(xy))
            triangles.append(tri + n_v)
            n_v += len(xy)
            tri_normal.append(np.tile(frame.normal, (len(tri), 1)))
            tri_tau.append(np.ones(len(tri)))
            tri_model.append(np.full(len(tri), "constant"))
            fronts.append(np.full(len(tri), o))
            backs.append(np.full(len(tri), -1))

    n_holes = sum(len(x) for x in triangles[1:])
    side = np.empty((t + n_holes, 2), dtype=np.int32)
    side[:t, 0] = patches.triangle_front_patch
    side[:t, 1] = np.where(patches.triangle_back_patch >= 0, patches.triangle_back_patch, -2)
    side[t:] = -3
    return DaylightScene(
        tracer=tracer
        if tracer is not None and len(triangles) == 1
        else RayTracer(np.concatenate(vertices), np.concatenate(triangles)),
        tri_normal=np.concatenate(tri_normal),
        tri_tau=np.concatenate(tri_tau),
        tri_model=np.concatenate(tri_model).astype(str),
        tri_front_opening=np.concatenate(fronts),
        tri_back_opening=np.concatenate(backs),
        cell_polygons_m=np.asarray(polys, dtype=float).reshape(-1, 4, 3),
        cell_of_polygon=np.asarray(poly_cell, dtype=np.int64),
        cell_centroid_m=np.asarray(centroid, dtype=float).reshape(-1, 3),
        cell_area_m2=np.asarray(area, dtype=float),
        cell_normal=np.asarray(normal, dtype=float).reshape(-1, 3),
        cell_opening=np.asarray(cell_opening, dtype=np.int64),
        opening_name=tuple(names),
        opening_tau=np.asarray(taus, dtype=float),
        opening_model=np.asarray(kinds, dtype=str),
        patch_cell=patch_cell,
        offset_m=ray_offset_m(patches.diagonal_m),
        tri_side=side,
    )


def first_hit(ds: DaylightScene, origins_m: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(m,) int64 the first triangle each ray (m, 3), (m, 3) hits, -1 for a miss: the
    tracer's triangle-only query (no distances), on its threads."""
    o = np.ascontiguousarray(origins_m, dtype=np.float32)
    d = np.ascontiguousarray(directions, dtype=np.float32)
    parts = ds.tracer.map_chunks(lambda a, b: ds.tracer.intersect_serial(o[a:b], d[a:b]), len(o), 1 << 16)
    return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, dtype=np.int64)


def trace_transmission(
    ds: DaylightScene, origins_m: np.ndarray, directions: np.ndarray, wanted_first=None
) -> tuple[np.ndarray, np.ndarray]:
    """Follow rays through glazing and holes until they leave the scene.

    wanted_first: None, or the first opening (int, or (m,) per ray; -1 for none) the
    caller keeps rays of: a ray whose first crossing against a front normal is another
    opening is not followed further, its τ set to 0 (its value is thrown away anyway)
    returns (τ (m,): product of transmittances, 0 if an opaque surface blocks the ray;
    first (m,): the first opening crossed against its front normal, -1 if none)
    """
    m = len(origins_m)
    factor = np.ones(m)
    first = np.full(m, -1, dtype=np.int64)
    o = np.array(origins_m, dtype=float)
    d = np.asarray(directions, dtype=float)
    want = None if wanted_first is None else np.broadcast_to(np.asarray(wanted_first, dtype=np.int64), (m,))
    alive = np.arange(m)
    for _ in range(MAX_CROSSINGS):
        if len(alive) == 0:
            break
        tri, dist = ds.tracer.intersect(o[alive], d[alive])
        hit = tri >= 0
        idx = alive[hit]
        t = tri[hit]
        tau_n = ds.tri_tau[t]
        opaque = tau_n <= 0
        factor[idx[opaque]] = 0.0
        go = ~opaque
        idx, t, tau_n = idx[go], t[go], tau_n[go]
        if len(idx) == 0:
            break
        cos = np.einsum("ij,ij->i", d[idx], ds.tri_normal[t])
        against = cos < 0
        cell = np.where(against, ds.tri_front_opening[t], ds.tri_back_opening[t])
        unset = (first[idx] < 0) & (cell >= 0)
        first[idx[unset]] = cell[unset]
        factor[idx] *= ds.tau_at(t, cos)
        step = dist[hit][go]
        if want is not None:  # rays that entered through another opening: not followed
            keep = (first[idx] < 0) | (first[idx] == want[idx])
            factor[idx[~keep]] = 0.0
            idx, step = idx[keep], step[keep]
        o[idx] = o[idx] + (step + ds.offset_m)[:, None] * d[idx]
        alive = idx
    else:
        factor[alive] = 0.0  # too many crossings: treat as blocked
    return factor, first


@dataclass(frozen=True)
class Crossings:
    """Where the light of rays that crossed glazing or holes went, per emitter row.

    via : (rows, cols, weights) hits on patches after at least one crossing
    transmitted : (rows, patches, weights) light passing through each glazed patch
    escape, back : (k,) weight that left the scene / was absorbed by black back faces
        (a back face of glazing absorbs only 1 − τ of what reaches it: the kernel's full
        count is corrected here)
    """

    via: tuple
    transmitted: tuple
    escape: np.ndarray
    back: np.ndarray


def follow_crossings(
    ds: DaylightScene,
    origins_m: np.ndarray,
    directions: np.ndarray,
    row: np.ndarray,
    n_rows: int,
    weight: np.ndarray | None = None,
) -> Crossings:
    """Follow rays whose first hit is glazing or a hole through it, with τ at each crossing.

    origins_m, directions : (m, 3) rays whose *first* hit is a crossable triangle (the
    caller has already counted that first hit); row : (m,) emitter row of each ray;
    weight : (m,) its weight (default 1). Each crossing multiplies the weight by τ of the
    pane at the ray's incidence (``constant`` or ``fresnel_glass``); the next hit is
    deposited with that weight, until the ray hits something opaque or leaves the scene.
    """
    m = len(origins_m)
    escape = np.zeros(n_rows)
    back = np.zeros(n_rows)
    via_r, via_c, via_w, tr_r, tr_c, tr_w = [], [], [], [], [], []
    o = np.asarray(origins_m, dtype=float)
    d = np.asarray(directions, dtype=float)
    w = np.ones(m) if weight is None else np.asarray(weight, dtype=float).copy()
    row = np.asarray(row)
    tri, dist = ds.tracer.intersect(o, d)
    keep = (tri >= 0) & ds.crossable[np.maximum(tri, 0)]
    o, d, w, row, tri, dist = o[keep], d[keep], w[keep], row[keep], tri[keep], dist[keep]
    for _ in range(MAX_CROSSINGS):
        if len(tri) == 0:
            break
        cos = np.einsum("ij,ij->i", d, ds.tri_normal[tri])
        side = np.where(cos < 0, ds.tri_side[tri, 0], ds.tri_side[tri, 1])
        tau = ds.tau_at(tri, cos)
        g = side >= 0
        tr_r.append(row[g])
        tr_c.append(side[g])
        tr_w.append(w[g] * tau[g])
        b = side == -2
        back -= np.bincount(row[b], weights=w[b] * tau[b], minlength=n_rows)
        w = w * tau
        o = o + (dist + ds.offset_m)[:, None] * d
        tri, dist = ds.tracer.intersect(o, d)
        miss = tri < 0
        escape += np.bincount(row[miss], weights=w[miss], minlength=n_rows)
        hit = ~miss
        o, d, w, row, tri, dist = o[hit], d[hit], w[hit], row[hit], tri[hit], dist[hit]
        cos = np.einsum("ij,ij->i", d, ds.tri_normal[tri])
        side = np.where(cos < 0, ds.tri_side[tri, 0], ds.tri_side[tri, 1])
        p = side >= 0
        via_r.append(row[p])
        via_c.append(side[p])
        via_w.append(w[p])
        b = side == -2
        back += np.bincount(row[b], weights=w[b], minlength=n_rows)
        go = ds.crossable[tri] & (w > 0)
        o, d, w, row, tri, dist = o[go], d[go], w[go], row[go], tri[go], dist[go]
    else:
        back += np.bincount(row, weights=w, minlength=n_rows)  # too many crossings: absorbed

    def cat(parts, dtype):
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)

    return Crossings(
        (cat(via_r, np.int64), cat(via_c, np.int64), cat(via_w, float)),
        (cat(tr_r, np.int64), cat(tr_c, np.int64), cat(tr_w, float)),
        escape,
        back,
    )


def segment_transmittance(ds: DaylightScene, origins_m: np.ndarray, targets_m: np.ndarray) -> np.ndarray:
    """Product of transmittances [-] along each segment origin → target (m,), 0 where an
    opaque surface blocks it; τ of each pane at the segment's incidence on it."""
    o = np.asarray(origins_m, dtype=float).copy()
    v = np.asarray(targets_m, dtype=float) - o
    length = np.linalg.norm(v, axis=1)
    ok = length > 0
    d = np.zeros_like(v)
    d[ok] = v[ok] / length[ok, None]
    remaining = length * (1 - 1e-6) - 1e-6 * ds.offset_m
    factor = np.where(ok, 1.0, 0.0)
    alive = np.flatnonzero(ok & (remaining > 0))
    for _ in range(MAX_CROSSINGS):
        if len(alive) == 0:
            break
        tri, dist = ds.tracer.intersect(o[alive], d[alive])
        hit = (tri >= 0) & (dist < remaining[alive])
        idx, t, dd = alive[hit], tri[hit], dist[hit]
        cos = np.einsum("ij,ij->i", d[idx], ds.tri_normal[t])
        factor[idx] *= ds.tau_at(t, cos)
        step = dd + ds.offset_m
        o[idx] += step[:, None] * d[idx]
        remaining[idx] -= step
        alive = idx[(factor[idx] > 0) & (remaining[idx] > 0)]
    else:
        factor[alive] = 0.0
    return factor


CELL_POINTS = 3  # random visibility points per side of each convex piece of an opening cell
CELL_POINTS_PATCH = 1  # for patches (many, averaged by the solve): one random point per piece
SUN_POINTS_COARSE = 4  # sun visibility points per side of a patch or cell piece
SUN_POINTS_FINE = 32  # where the coarse ones disagree


def polygon_points(polys_m: np.ndarray, per_side: int) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint-rule points on convex pieces (m, 4, 3) (parallelograms, or triangles padded
    by repeating the last vertex): a per_side × per_side grid mapped bilinearly
    (parallelograms) or by the collapsed-square map (triangles).

    returns points_m (m, s, 3), weights_m2 (m, s) (area each point stands for; Σ = area)
    """
    g = (np.arange(per_side) + 0.5) / per_side
    u, v = (x.ravel() for x in np.meshgrid(g, g))
    a, b, c, d = (polys_m[:, k, None, :] for k in range(4))
    tri = np.all(np.isclose(polys_m[:, 2], polys_m[:, 3]), axis=1)
    quad_pts = a + u[None, :, None] * (b - a) + v[None, :, None] * (d - a)
    quad_area = np.linalg.norm(np.cross(b[:, 0] - a[:, 0], d[:, 0] - a[:, 0]), axis=1)
    # triangle (a, b, c): p = a + u (b − a) + u v (c − b), Jacobian 2 A u
    tri_pts = a + u[None, :, None] * (b - a) + (u * v)[None, :, None] * (c - b)
    tri_area = 0.5 * np.linalg.norm(np.cross(b[:, 0] - a[:, 0], c[:, 0] - a[:, 0]), axis=1)
    pts = np.where(tri[:, None, None], tri_pts, quad_pts)
    w_quad = np.broadcast_to(quad_area[:, None] / len(u), (len(polys_m), len(u)))
    w_tri = tri_area[:, None] * 2.0 * u[None, :] / len(u)
    return pts, np.where(tri[:, None], w_tri, w_quad)


def _cell_grid(ds: DaylightScene, per_side: int) -> tuple:
    """Strata on every opening cell: a per_side × per_side grid on each convex piece.

    returns piece (q,), column (q,), row (q,) of each stratum, CSR pointers (k + 1,) into
    them per cell, and per_side
    """
    order = np.argsort(ds.cell_of_polygon, kind="stable")
    g = np.arange(per_side)
    gu, gv = (x.ravel() for x in np.meshgrid(g, g))
    s = len(gu)
    piece = np.repeat(order, s)
    counts = np.bincount(ds.cell_of_polygon, minlength=ds.n_cells) * s
    ptr = np.concatenate([[0], np.cumsum(counts)])
    return piece, np.tile(gu, len(order)), np.tile(gv, len(order)), ptr, per_side


def _expand(ptr: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For pairs with cells (p,), the owning pair (q,) and stratum index (q,) of every
    stratum of each pair's cell."""
    counts = ptr[cells + 1] - ptr[cells]
    pair = np.repeat(np.arange(len(cells)), counts)
    start = np.repeat(ptr[cells] - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return pair, start + np.arange(counts.sum())


class StratumMidpoints:
    """Stands for the seeded generator of ``_opening_pairs``: ``random`` gives 0.5, so each
    stratum's point is its midpoint, the same for every receiver (a deterministic midpoint
    rule over the cells: ``through_openings_lx(midpoints=True)``)."""

    def random(self, shape) -> np.ndarray:
        return np.full(shape, 0.5)


def _jittered_points(ds: DaylightScene, grid, q: np.ndarray, rng: np.random.Generator, per_side: int):
    """One uniformly random point in each stratum q (m,): points (m, 3) [m] and the area
    each stands for [m²] (m,) (an unbiased area quadrature of the cells)."""
    piece, gu, gv = grid[:3]
    j = piece[q]
    xi = rng.random((len(q), 2))
    u = (gu[q] + xi[:, 0]) / per_side
    v = (gv[q] + xi[:, 1]) / per_side
    pa, ab, ad, bc, is_tri, quad_a, tri_2a = ds.cell_piece_frames
    tri = is_tri[j]
    # parallelogram a + u (b − a) + v (d − a); triangle a + u (b − a) + u v (c − b)
    second = np.where(tri[:, None], bc[j], ad[j])
    pts = pa[j] + u[:, None] * ab[j] + np.where(tri, u * v, v)[:, None] * second
    n2 = per_side * per_side
    return pts, np.where(tri, tri_2a[j] * u, quad_a[j]) / n2


def _through_cell_samples(ds, origin_m, normal, cells, grid, rng):
    """Random points, one per stratum of each receiver–cell pair's cell (p pairs, q points).

    Each point stands for its stratum with the differential form-factor weight
    w_k cos θ_r cos θ_c / d²; the value along it is τ (product of transmittances, the ray
    counting only if its first crossing against an opening's normal is this cell). The
    points are random within their strata, so partial visibility through a cell (an
    obstruction, a mullion, an overhang's edge) is estimated without bias, never decided
    once per cell.

    returns pair (q,) the pair of each point, directions (q, 3) from the receiver through
    the point, kernel_vis (q,) the point's weight × τ, kernel_total (p,) Σ weight per pair
    (1 where the pair has none)
    """
    pair, q = _expand(grid[3], cells)
    pts, wts = _jittered_points(ds, grid, q, rng, grid[4])
    o = origin_m[pair]
    v = pts - o
    dist2 = np.einsum("ij,ij->i", v, v)
    w = v / np.sqrt(dist2)[:, None]
    cos_r = np.clip(np.einsum("ij,ij->i", w, normal[pair]), 0.0, None)
    cos_c = np.clip(-np.einsum("ij,ij->i", w, ds.cell_normal[cells[pair]]), 0.0, None)
    kernel = wts * cos_r * cos_c / dist2
    opening = ds.cell_opening[cells[pair]]
    tau, first = trace_transmission(ds, o, w, wanted_first=opening)
    vis = np.where(first == opening, tau, 0.0)
    total = np.bincount(pair, weights=kernel, minlength=len(cells))
    total = np.where(total > 0, total, 1.0)
    return pair, w, kernel * vis, total


def _through_cell_values(ds, sky, origin_m, normal, cells, grid, rng):
    """Visible-fraction-weighted sky luminance and ground weight of each receiver–cell pair
    (p,), over random points, one per stratum of the cell (``_through_cell_samples``):
    (sky [cd/m²] (p,), ground [-] (p,)); the value along a point is τ times the sky
    luminance there, or times 1 for the ground (scaled by the ground luminance later)."""
    pair, w, kernel_vis, total = _through_cell_samples(ds, origin_m, normal, cells, grid, rng)
    up = w[:, 2] > 0
    lum = np.where(up, sky.luminance_cd_m2(w), 0.0)
    n = len(cells)
    sky_v = np.bincount(pair, weights=kernel_vis * lum, minlength=n) / total
    ground_v = np.bincount(pair, weights=kernel_vis * ~up, minlength=n) / total
    return sky_v, ground_v


def _opening_pairs(ds: DaylightScene, points_m: np.ndarray, normals: np.ndarray, seed: int, block: int):
    """Receiver–cell pairs that see each other, ``block`` receivers at a time.

    Yields (start, count, r (p,) receiver in the block, c (p,) cell, π F_c (p,) [-], origins
    (count, 3) [m] (the receivers lifted off their surface), rng): the exact
    contour-integral form factor of every cell from every receiver, and the seeded
    generator of the block (``[seed, 5, start]``).
    """
    tris, ct = ds.cell_polygons_m, ds.cell_of_polygon
    for a in range(0, len(points_m), block):
        p = points_m[a : a + block]
        n = normals[a : a + block]
        ff_t = contour_form_factor(p[:, None, :], n[:, None, :], tris[None, :, :, :])  # (b, tri)
        ff = np.asarray(ff_t @ _one_hot(ct, ds.n_cells))  # (b, cells)
        r, c = np.nonzero(ff > 1e-12)
        if len(r) == 0:
            continue
        rng = np.random.default_rng([seed, 5, a])
        yield a, len(p), r, c, np.pi * ff[r, c], p + ds.offset_m * n, rng


def through_openings_lx(
    ds: DaylightScene,
    sky: SkyDistribution,
    points_m: np.ndarray,
    normals: np.ndarray,
    seed: int = 0,
    block: int = 1024,
    per_side: int = CELL_POINTS,
    midpoints: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Path (a): light arriving through each opening cell: sky [lx] (m,) and ground per unit
    ground luminance [lx per cd/m²] (m,).

    Per receiver and cell: π F_c (exact contour-integral form factor) × the kernel-weighted
    mean of τ·L over per_side² random points per convex piece of the cell, one in each
    stratum (``_through_cell_values``; seeded). At the default 3 × 3 the mean sky component
    of 25 points under a roof opening half-hidden by a bar spreads by 0.2 % over seeds
    (0.8 % at 2 × 2; patches use one point per piece: still unbiased, and the solve
    averages them). ``midpoints``: the strata's midpoints instead (``StratumMidpoints``):
    no noise, and every receiver sees the same cell points (the adaptive mesh's E₀,
    engine.hierarchical.daylight).
    """
    m = len(points_m)
    sky_out = np.zeros(m)
    ground_out = np.zeros(m)
    if ds.n_cells == 0 or m == 0:
        return sky_out, ground_out
    grid = _cell_grid(ds, per_side)
    for a, count, r, c, f, origin, rng in _opening_pairs(ds, points_m, normals, seed, block):
        n = normals[a : a + count]
        sky_v, ground_v = _through_cell_values(
            ds, sky, origin[r], n[r], c, grid, StratumMidpoints() if midpoints else rng
        )
        sky_out[a : a + count] += np.bincount(r, weights=f * sky_v, minlength=count)
        ground_out[a : a + count] += np.bincount(r, weights=f * ground_v, minlength=count)
    return sky_out, ground_out


def through_openings_per_bin(
    ds: DaylightScene,
    bin_of,
    n_bins: int,
    points_m: np.ndarray,
    normals: np.ndarray,
    seed: int = 0,
    block: int = 1024,
    per_side: int = CELL_POINTS,
    cell_group: np.ndarray | None = None,
    n_groups: int = 1,
    progress=None,
) -> list:
    """Path (a) binned by direction: the illuminance through the openings per unit
    luminance of each direction bin [lx per cd/m²] — the same points, rays, weights and
    seeds as ``through_openings_lx``, with each point's τ·(kernel weight) put in the bin
    of its direction instead of multiplied by L there. So Σ_b C[:, b] L_b is
    ``through_openings_lx`` of a sky whose luminance is L_b over bin b (a ground bin
    holds the ground's share, as ``through_openings_lx``'s ground output).

    bin_of: (q, 3) unit directions -> (q,) int bins in [0, n_bins); cell_group: (cells,)
    group 0..n_groups−1 of each opening cell (all 0 when None); progress: called with the
    fraction of receivers done after each block
    returns one scipy.sparse CSR matrix (m, n_bins) per group [lx per cd/m²]
    """
    import scipy.sparse as sp

    m = len(points_m)
    groups = np.zeros(ds.n_cells, dtype=np.int64) if cell_group is None else np.asarray(cell_group)
    blocks: list[list] = [[] for _ in range(n_groups)]
    if ds.n_cells > 0 and m > 0:
        grid = _cell_grid(ds, per_side)
        done = 0
        for a, count, r, c, f, origin, rng in _opening_pairs(ds, points_m, normals, seed, block):
            for g in range(n_groups):  # blocks with no visible cell are all zero
                blocks[g].append(sp.csr_matrix((a - done, n_bins)))
            n = normals[a : a + count]
            pair, w, kernel_vis, total = _through_cell_samples(ds, origin[r], n[r], c, grid, rng)
            value = f[pair] * kernel_vis / total[pair]
            g_of = groups[c[pair]]
            b = np.asarray(bin_of(w), dtype=np.int64)
            for g in range(n_groups):
                sel = (g_of == g) & (value != 0)
                blocks[g].append(
                    sp.coo_matrix((value[sel], (r[pair][sel], b[sel])), shape=(count, n_bins)).tocsr()
                )
            done = a + count
            if progress is not None:
                progress(done / m)
        for g in range(n_groups):
            blocks[g].append(sp.csr_matrix((m - done, n_bins)))
    if not blocks[0]:
        return [sp.csr_matrix((m, n_bins)) for _ in range(n_groups)]
    return [sp.vstack(b, format="csr") for b in blocks]


def _one_hot(index: np.ndarray, n: int):
    import scipy.sparse as sp

    return sp.csr_matrix((np.ones(len(index)), (np.arange(len(index)), index)), shape=(len(index), n))


def _open_sky_rays(
    ds: DaylightScene, points_m: np.ndarray, normals: np.ndarray, rays: int, seed: int, shared: bool = False
):
    """Path (b)'s rays: cosine-weighted directions (m·rays, 3), rays per receiver
    consecutive, and each ray's τ if it leaves the scene without entering through an
    opening, else 0 (m·rays,). ``shared``: every receiver the same Sobol' shift (the same
    directions in its own frame), so that receivers of one plane share their noise.

    ``trace_transmission(wanted_first=-1)``'s numbers, found with a first triangle-only
    pass (``first_hit``): a ray whose first hit is opaque has τ = 0, one whose first hit is
    glazing or a hole crossed the way that enters an opening is dropped (0), one that hits
    nothing leaves with τ = 1; only the rays first crossing glazing or a hole the other way
    are followed further. In a closed room every ray is settled by the first pass.
    """
    m = len(points_m)
    samples = ShiftedSobol(rays, 2, 1 if shared else m, seed, stream=3)
    frames = Frames(normals)
    idx = np.arange(m)
    u = samples.dims(np.zeros(m, dtype=np.int64) if shared else idx, (0, 1))
    dirs = frames.cosine_directions(idx, *u).astype(float).reshape(-1, 3)
    origins = np.broadcast_to((points_m + ds.offset_m * normals)[:, None, :], (m, rays, 3)).reshape(-1, 3)
    tri = first_hit(ds, origins, dirs)
    seen = (tri < 0).astype(float)
    hit = np.flatnonzero(tri >= 0)
    t = tri[hit]
    cos = np.einsum("ij,ij->i", dirs[hit], ds.tri_normal[t])
    enters = np.where(cos < 0, ds.tri_front_opening[t], ds.tri_back_opening[t])
    go = hit[(ds.tri_tau[t] > 0) & (enters < 0)]  # crossed without entering an opening
    if len(go):
        tau, first = trace_transmission(ds, origins[go], dirs[go], wanted_first=-1)
        seen[go] = np.where(first < 0, tau, 0.0)
    return dirs, seen


def open_sky_lx(
    ds: DaylightScene,
    sky: SkyDistribution,
    points_m: np.ndarray,
    normals: np.ndarray,
    rays: int,
    seed: int,
    shared: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Path (b): sky and ground seen directly, not through an opening (``shared``: the
    same directions from every receiver, ``_open_sky_rays``).

    returns (sky [lx] (m,), ground per unit ground luminance [lx per cd/m²] (m,), standard
    error of sky + its ground [lx] (m,))
    """
    m = len(points_m)
    if m == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    d, seen = _open_sky_rays(ds, points_m, normals, rays, seed, shared)
    up = d[:, 2] > 0
    sky_v = (seen * np.where(up, sky.luminance_cd_m2(d), 0.0)).reshape(m, rays) * np.pi
    ground_v = (seen * ~up).reshape(m, rays) * np.pi
    both = sky_v + sky.sky_ground_luminance_cd_m2 * ground_v
    return sky_v.mean(axis=1), ground_v.mean(axis=1), both.std(axis=1) / np.sqrt(rays)


def open_sky_per_bin(
    ds: DaylightScene, bin_of, n_bins: int, points_m: np.ndarray, normals: np.ndarray, rays: int, seed: int
):
    """Path (b) binned by direction: the sky and ground seen directly, per unit luminance
    of each direction bin [lx per cd/m²] — ``open_sky_lx``'s rays and seeds, each ray's
    π τ / rays put in the bin of its direction (``bin_of`` as ``through_openings_per_bin``).

    returns a scipy.sparse CSR matrix (m, n_bins) [lx per cd/m²]
    """
    import scipy.sparse as sp

    m = len(points_m)
    if m == 0:
        return sp.csr_matrix((0, n_bins))
    d, seen = _open_sky_rays(ds, points_m, normals, rays, seed)
    hit = np.flatnonzero(seen > 0)
    row = hit // rays
    b = np.asarray(bin_of(d[hit]), dtype=np.int64)
    return sp.coo_matrix((np.pi * seen[hit] / rays, (row, b)), shape=(m, n_bins)).tocsr()


def sun_lx(
    ds: DaylightScene, sky: SkyDistribution, points_m: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Direct sun [lx]: E_dn cos θ τ along a shadow ray (m,), zero without a direct sun;
    and the part of it that came in through an opening [lx] (m,)."""
    m = len(points_m)
    out = np.zeros(m)
    via = np.zeros(m)
    sun = sky.sun
    if sun is None or not sun.has_direct or m == 0:
        return out, via
    s = np.asarray(sun.direction, dtype=float)
    cos = normals @ s
    lit = np.flatnonzero(cos > 0)
    if len(lit):
        origins = points_m[lit] + ds.offset_m * normals[lit]
        tau, first = trace_transmission(ds, origins, np.broadcast_to(s, (len(lit), 3)))
        out[lit] = sun.direct_normal_illuminance_lx * cos[lit] * tau
        via[lit] = np.where(first >= 0, out[lit], 0.0)
    return out, via


def _sun_fraction(ds, s, pts_fn, normals, owners, block: int = 256):
    """Mean τ along the sun direction s (3,) over sample points of each owner (k,), and the
    part through openings; ``pts_fn(per_side, owners) -> (points (k, q, 3), weights (k, q))``
    (coarse grid everywhere, the fine one where the coarse values differ)."""

    def level(per_side, idx):
        pts, w = pts_fn(per_side, idx)
        k, q = w.shape
        origins = (pts + ds.offset_m * normals[idx][:, None, :]).reshape(-1, 3)
        tau, first = trace_transmission(ds, origins, np.broadcast_to(s, (k * q, 3)))
        tau = tau.reshape(k, q)
        via = np.where(first.reshape(k, q) >= 0, tau, 0.0)
        wsum = w.sum(axis=1)
        return (w * tau).sum(axis=1) / wsum, (w * via).sum(axis=1) / wsum, tau.min(axis=1) != tau.max(axis=1)

    frac, frac_via, mixed = level(SUN_POINTS_COARSE, owners)
    todo = np.flatnonzero(mixed)
    for a in range(0, len(todo), block):
        k = todo[a : a + block]
        frac[k], frac_via[k], _ = level(SUN_POINTS_FINE, owners[k])
    return frac, frac_via


def patch_sun_lx(ds: DaylightScene, sky: SkyDistribution, patches: PatchSet) -> tuple[np.ndarray, np.ndarray]:
    """Direct sun averaged over each patch [lx] (n,), and the part through openings (n,).

    The sunlit fraction is integrated by visibility sampling inside the patch: a
    SUN_POINTS_COARSE² grid of shadow rays along the sun; where they disagree (a sun-patch
    edge crosses the patch), a SUN_POINTS_FINE² grid. For a straight shadow edge the
    midpoint grid's error is at most one row of fine cells, 1/SUN_POINTS_FINE of the patch's
    sun, and typically far less (the cut cells' errors cancel along the edge).
    """
    from .formfactors import PatchSampler

    n = patches.n_patches
    sun = sky.sun
    if sun is None or not sun.has_direct:
        return np.zeros(n), np.zeros(n)
    s = np.asarray(sun.direction, dtype=float)
    cos = patches.normal @ s
    lit = np.flatnonzero(cos > 0)
    out = np.zeros(n)
    via = np.zeros(n)
    if len(lit) == 0:
        return out, via
    sampler = PatchSampler(patches)

    def pts_fn(per_side, owners):
        g = (np.arange(per_side) + 0.5) / per_side
        u1, u2 = (x.ravel() for x in np.meshgrid(g, g))
        q = len(u1)
        u0 = (np.arange(q) * 0.6180339887498949 + 0.5) % 1.0
        k = len(owners)
        pts = sampler.points(owners, np.tile(u0, (k, 1)), np.tile(u1, (k, 1)), np.tile(u2, (k, 1)))
        return pts.astype(float), np.ones((k, q))

    frac, frac_via = _sun_fraction(ds, s, pts_fn, patches.normal, lit)
    e = sun.direct_normal_illuminance_lx * cos[lit]
    out[lit] = e * frac
    via[lit] = e * frac_via
    return out, via


@dataclass(frozen=True)
class DaylightDirect:
    """Direct daylight on receivers, split by path and by source.

    sky_via_lx, sky_open_lx: the sky vault through openings (path a) / seen directly
    (path b) [lx]; ground_via, ground_open: the ground below the horizon, per unit ground
    luminance [lx per cd/m²]; sun_lx: direct sun [lx]; sun_via_lx: the part of it that
    came through an opening [lx]; noise_lx: standard error of path b (sky + its ground)
    ground_sky_cd_m2, ground_sun_cd_m2: ground luminance lit by the sky / by the sun
    """

    sky_via_lx: np.ndarray
    sky_open_lx: np.ndarray
    ground_via: np.ndarray
    ground_open: np.ndarray
    sun_lx: np.ndarray
    sun_via_lx: np.ndarray
    noise_lx: np.ndarray
    ground_sky_cd_m2: float
    ground_sun_cd_m2: float

    @property
    def sky_lx(self) -> np.ndarray:
        """The sky vault alone, both paths [lx] (the sky component's numerator)."""
        return self.sky_via_lx + self.sky_open_lx

    @property
    def ground_lx(self) -> np.ndarray:
        """The ground lit by the sky alone, both paths [lx]."""
        return self.ground_sky_cd_m2 * (self.ground_via + self.ground_open)

    @property
    def sky_part_lx(self) -> np.ndarray:
        """Everything the sky gives directly: vault + the ground it lights [lx]."""
        return self.sky_lx + self.ground_lx

    @property
    def sun_part_lx(self) -> np.ndarray:
        """Everything the sun gives directly: the sun + the ground it lights [lx]."""
        return self.sun_lx + self.ground_sun_cd_m2 * (self.ground_via + self.ground_open)

    @property
    def not_via_openings_lx(self) -> np.ndarray:
        """What did not come in through an opening [lx]."""
        ground = (self.ground_sky_cd_m2 + self.ground_sun_cd_m2) * self.ground_open
        return self.sky_open_lx + ground + self.sun_lx - self.sun_via_lx


def per_opening_lm(ds: DaylightScene, cell_flux_lm: np.ndarray) -> dict[str, float]:
    """Cell fluxes [lm] summed per opening (aperture, transmitting surface or hole)."""
    out: dict[str, float] = {}
    for o, f in zip(ds.cell_opening, cell_flux_lm, strict=True):
        name = ds.opening_name[o]
        out[name] = out.get(name, 0.0) + float(f)
    return out


def _cell_ray_origins(ds: DaylightScene, u_piece, u, v) -> np.ndarray:
    """Uniform points on each cell (k, r, 3) [m] from uniform numbers (k, r): ``u_piece``
    picks a convex piece by area, (u, v) place the point in it."""
    polys = ds.cell_polygons_m
    area = polygon_points(polys, 1)[1][:, 0]
    order = np.argsort(ds.cell_of_polygon, kind="stable")
    cum = np.cumsum(area[order])
    owner = ds.cell_of_polygon[order]
    start = np.concatenate([[0.0], cum])[np.searchsorted(owner, np.arange(ds.n_cells))]
    key = owner + (cum - start[owner]) / ds.cell_area_m2[owner]
    key[np.r_[np.flatnonzero(np.diff(owner)), len(owner) - 1]] = np.arange(ds.n_cells) + 1.0
    k = np.arange(ds.n_cells)[:, None]
    entry = np.minimum(np.searchsorted(key, k + np.clip(u_piece, 0, 1 - 1e-12), side="right"), len(key) - 1)
    pa, pb, pc, pd = (polys[order][entry][..., j, :] for j in range(4))
    tri = np.all(np.isclose(pc, pd), axis=-1)[..., None]
    su = np.sqrt(u)[..., None]
    quad_pt = pa + u[..., None] * (pb - pa) + v[..., None] * (pd - pa)
    tri_pt = pa + su * (pb - pa) + su * v[..., None] * (pc - pb)
    return np.where(tri, tri_pt, quad_pt)


def opening_inflow_lm(
    ds: DaylightScene, sky: SkyDistribution, seed: int, rays: int = INFLOW_RAYS
) -> np.ndarray:
    """Daylight flux entering through each opening cell [lm] (k,), measured at the opening.

    Each cell's outer face gathers sky, ground and sun over its outward hemisphere
    (cosine-weighted rays from points spread over the cell, with obstructions outside),
    weighted by the cell's own transmittance at each ray's incidence; the sun by the same
    adaptive visibility sampling as patches. Light arriving through another opening first
    (a glazed partition lit through a window) is left out: it entered there. Independent of
    the receivers' direct light, so the energy balance compares two estimates.
    """
    if ds.n_cells == 0:
        return np.zeros(0)
    k = ds.n_cells
    out_n = -ds.cell_normal
    samples = ShiftedSobol(rays, 5, k, seed, stream=4)
    idx = np.arange(k)
    u = samples.dims(idx, (0, 1, 2, 3, 4))
    dirs = Frames(out_n).cosine_directions(idx, u[0], u[1]).astype(float)
    start = _cell_ray_origins(ds, u[2].astype(float), u[3].astype(float), u[4].astype(float))
    origins = (start + ds.offset_m * out_n[:, None, :]).reshape(-1, 3)
    tau_path, first = trace_transmission(ds, origins, dirs.reshape(-1, 3))
    # light that reached this cell through another opening (an interior glazed partition
    # lit through a window) was counted where it entered: count it once
    tau_path = np.where(first < 0, tau_path, 0.0)
    lum = sky.luminance_with_ground_cd_m2(dirs.reshape(-1, 3))
    cos_cell = np.einsum("kri,ki->kr", dirs, out_n).reshape(-1)
    tau_cell = _cell_transmittance(ds, np.repeat(idx, rays), cos_cell)
    e = np.pi * (tau_path * lum * tau_cell).reshape(k, rays).mean(axis=1)
    flux = e * ds.cell_area_m2
    sun = sky.sun
    if sun is not None and sun.has_direct:
        s = np.asarray(sun.direction, dtype=float)
        poly_cell = ds.cell_of_polygon
        cos = out_n[poly_cell] @ s
        lit = np.flatnonzero(cos > 0)
        if len(lit):

            def pts_fn(per_side, owners):
                return polygon_points(ds.cell_polygons_m[owners], per_side)

            frac, frac_via = _sun_fraction(ds, s, pts_fn, out_n[poly_cell], lit)
            frac = frac - frac_via  # counted where it entered, as above
            area = polygon_points(ds.cell_polygons_m[lit], 1)[1][:, 0]
            c = poly_cell[lit]
            sun_lm = (
                sun.direct_normal_illuminance_lx
                * cos[lit]
                * frac
                * area
                * _cell_transmittance(ds, c, cos[lit])
            )
            flux += np.bincount(c, weights=sun_lm, minlength=k)
    return flux


def _cell_transmittance(ds: DaylightScene, cells: np.ndarray, cos: np.ndarray) -> np.ndarray:
    """τ of each cell's own pane at the given incidence cosines (1 for holes)."""
    out = np.ones(len(cells))
    opening = ds.cell_opening[cells]
    models = ds.opening_model[opening]
    for mdl in np.unique(models):
        sel = models == mdl
        out[sel] = transmittance(ds.opening_tau[opening[sel]], cos[sel], str(mdl))
    return out
