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
    over the source, as DESIGN.md requires.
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
OPEN_SKY_RAYS_PATCH = 64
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

    @property
    def n_cells(self) -> int:
        return len(self.cell_area_m2)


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
    )


def trace_transmission(
    ds: DaylightScene, origins_m: np.ndarray, directions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Follow rays through glazing and holes until they leave the scene.

    returns (τ (m,): product of transmittances, 0 if an opaque surface blocks the ray;
    first (m,): the first opening crossed against its front normal, -1 if none)
    """
    m = len(origins_m)
    factor = np.ones(m)
    first = np.full(m, -1, dtype=np.int64)
    o = np.asarray(origins_m, dtype=float).copy()
    d = np.asarray(directions, dtype=float)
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
        tau = np.ones(len(idx))
        for model in np.unique(ds.tri_model[t]):
            sel = ds.tri_model[t] == model
            tau[sel] = transmittance(tau_n[sel], np.abs(cos[sel]), str(model))
        factor[idx] *= tau
        o[idx] = o[idx] + (dist[hit][go] + ds.offset_m)[:, None] * d[idx]
        alive = idx
    else:
        factor[alive] = 0.0  # too many crossings: treat as blocked
    return factor, first


def through_openings_lx(
    ds: DaylightScene, sky: SkyDistribution, points_m: np.ndarray, normals: np.ndarray, block: int = 2048
) -> np.ndarray:
    """Path (a): sky and ground light arriving through each opening cell [lx], (m,)."""
    m = len(points_m)
    out = np.zeros(m)
    if ds.n_cells == 0 or m == 0:
        return out
    tris, ct = ds.cell_polygons_m, ds.cell_of_polygon
    for a in range(0, m, block):
        p = points_m[a : a + block]
        n = normals[a : a + block]
        ff_t = contour_form_factor(p[:, None, :], n[:, None, :], tris[None, :, :, :])  # (b, tri)
        ff = np.asarray(ff_t @ _one_hot(ct, ds.n_cells))  # (b, cells)
        r, c = np.nonzero(ff > 1e-12)
        if len(r) == 0:
            continue
        origin = p[r] + ds.offset_m * n[r]
        v = ds.cell_centroid_m[c] - origin
        w = v / np.linalg.norm(v, axis=1, keepdims=True)
        tau, first = trace_transmission(ds, origin, w)
        ok = first == ds.cell_opening[c]
        lum = sky.luminance_with_ground_cd_m2(w)
        contrib = np.pi * ff[r[ok], c[ok]] * tau[ok] * lum[ok]
        out[a : a + len(p)] += np.bincount(r[ok], weights=contrib, minlength=len(p))
    return out


def _one_hot(index: np.ndarray, n: int):
    import scipy.sparse as sp

    return sp.csr_matrix((np.ones(len(index)), (np.arange(len(index)), index)), shape=(len(index), n))


def open_sky_lx(
    ds: DaylightScene, sky: SkyDistribution, points_m: np.ndarray, normals: np.ndarray, rays: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Path (b): sky and ground seen directly, not through an opening [lx]; and its noise."""
    m = len(points_m)
    if m == 0:
        return np.zeros(0), np.zeros(0)
    samples = ShiftedSobol(rays, 2, m, seed, stream=3)
    frames = Frames(normals)
    idx = np.arange(m)
    dirs = frames.cosine_directions(idx, *samples.dims(idx, (0, 1))).astype(float)
    origins = np.broadcast_to((points_m + ds.offset_m * normals)[:, None, :], dirs.shape)
    tau, first = trace_transmission(ds, origins.reshape(-1, 3), dirs.reshape(-1, 3))
    lum = sky.luminance_with_ground_cd_m2(dirs.reshape(-1, 3))
    value = np.where(first < 0, tau * lum, 0.0).reshape(m, rays) * np.pi
    return value.mean(axis=1), value.std(axis=1) / np.sqrt(rays)


def sun_lx(
    ds: DaylightScene, sky: SkyDistribution, points_m: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Direct sun [lx]: E_dn cos θ τ along a shadow ray (m,), zero without a direct sun;
    and whether it came in through an opening (m,) bool."""
    m = len(points_m)
    out = np.zeros(m)
    via = np.zeros(m, dtype=bool)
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
        via[lit] = first >= 0
    return out, via


@dataclass(frozen=True)
class DaylightDirect:
    """Direct daylight on receivers [lx], split by path.

    sky_via_lx: sky and ground through openings (path a); sky_open_lx: seen directly
    (path b); sun_lx: direct sun; sun_via: whether the sun came through an opening;
    noise_lx: standard error of path b
    """

    sky_via_lx: np.ndarray
    sky_open_lx: np.ndarray
    sun_lx: np.ndarray
    sun_via: np.ndarray
    noise_lx: np.ndarray

    @property
    def sky_lx(self) -> np.ndarray:
        """Sky and ground, both paths [lx] (the sky component's numerator)."""
        return self.sky_via_lx + self.sky_open_lx

    @property
    def total_lx(self) -> np.ndarray:
        return self.sky_lx + self.sun_lx

    @property
    def not_via_openings_lx(self) -> np.ndarray:
        """What did not come in through an opening [lx]."""
        return self.sky_open_lx + np.where(self.sun_via, 0.0, self.sun_lx)


def direct_daylight(
    ds: DaylightScene,
    sky: SkyDistribution,
    points_m: np.ndarray,
    normals: np.ndarray,
    open_rays: int,
    seed: int,
    open_points_m: np.ndarray | None = None,
    open_normals: np.ndarray | None = None,
    open_index: np.ndarray | None = None,
) -> DaylightDirect:
    """Sky (through openings and open), ground and sun straight onto receivers.

    The open-sky path may be evaluated on other points (``open_points_m``, e.g. patch
    centroids when the receivers are quadrature points), mapped back by ``open_index``.
    """
    a = through_openings_lx(ds, sky, points_m, normals)
    if open_points_m is None:
        b, noise = open_sky_lx(ds, sky, points_m, normals, open_rays, seed)
    else:
        b, noise = open_sky_lx(ds, sky, open_points_m, open_normals, open_rays, seed)
        b, noise = b[open_index], noise[open_index]
    sun, via = sun_lx(ds, sky, points_m, normals)
    return DaylightDirect(a, b, sun, via, noise)


def per_opening_lm(ds: DaylightScene, cell_flux_lm: np.ndarray) -> dict[str, float]:
    """Cell fluxes [lm] summed per opening (aperture, transmitting surface or hole)."""
    out: dict[str, float] = {}
    for o, f in zip(ds.cell_opening, cell_flux_lm, strict=True):
        name = ds.opening_name[o]
        out[name] = out.get(name, 0.0) + float(f)
    return out


def opening_inflow_lm(
    ds: DaylightScene, sky: SkyDistribution, seed: int, rays: int = INFLOW_RAYS
) -> np.ndarray:
    """Daylight flux entering through each opening cell [lm] (k,), measured at the opening.

    Each cell's outer face gathers sky, ground and sun over its outward hemisphere
    (cosine-weighted rays, with obstructions outside), weighted by the cell's own
    transmittance at each ray's incidence. Independent of the receivers' direct light, so
    the energy balance compares two estimates.
    """
    if ds.n_cells == 0:
        return np.zeros(0)
    k = ds.n_cells
    out_n = -ds.cell_normal
    start = ds.cell_centroid_m + ds.offset_m * out_n
    samples = ShiftedSobol(rays, 2, k, seed, stream=4)
    idx = np.arange(k)
    dirs = Frames(out_n).cosine_directions(idx, *samples.dims(idx, (0, 1))).astype(float)
    origins = np.broadcast_to(start[:, None, :], dirs.shape).reshape(-1, 3)
    tau_path, _ = trace_transmission(ds, origins, dirs.reshape(-1, 3))
    lum = sky.luminance_with_ground_cd_m2(dirs.reshape(-1, 3))
    cos_cell = np.einsum("kri,ki->kr", dirs, out_n).reshape(-1)
    tau_cell = _cell_transmittance(ds, np.repeat(idx, rays), cos_cell)
    e = np.pi * (tau_path * lum * tau_cell).reshape(k, rays).mean(axis=1)
    sun = sky.sun
    if sun is not None and sun.has_direct:
        s = np.asarray(sun.direction, dtype=float)
        cos = out_n @ s
        lit = np.flatnonzero(cos > 0)
        if len(lit):
            tau_s, _ = trace_transmission(ds, start[lit], np.broadcast_to(s, (len(lit), 3)))
            e[lit] += (
                sun.direct_normal_illuminance_lx * cos[lit] * tau_s * _cell_transmittance(ds, lit, cos[lit])
            )
    return e * ds.cell_area_m2


def _cell_transmittance(ds: DaylightScene, cells: np.ndarray, cos: np.ndarray) -> np.ndarray:
    """τ of each cell's own pane at the given incidence cosines (1 for holes)."""
    out = np.ones(len(cells))
    opening = ds.cell_opening[cells]
    models = ds.opening_model[opening]
    for mdl in np.unique(models):
        sel = models == mdl
        out[sel] = transmittance(ds.opening_tau[opening[sel]], cos[sel], str(mdl))
    return out
