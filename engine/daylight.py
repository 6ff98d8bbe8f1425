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

from .contour import contour_form_factor
from .geometry import plane_frame, polygon_2d
from .glazing import transmittance
from .patches import PatchSet, _triangulate, grid_pieces
from .rays import RayTracer, ray_offset_m
from .sampling import Frames, ShiftedSobol
from .scene import Scene
from .sky import SkyDistribution

MAX_CROSSINGS = 8
OPEN_SKY_RAYS_PATCH = 64
INFLOW_RAYS = 1024


@dataclass(frozen=True)
class DaylightScene:
    """The geometry daylight is traced against: the patches' triangles plus hole cells.

    tracer : RayTracer over all triangles (patch triangles first, then hole triangles)
    tri_normal : (t, 3) front normal of each triangle
    tri_tau : (t,) transmittance at normal incidence (1 for holes, 0 for opaque)
    tri_model : (t,) transmission model per triangle ("constant" / "fresnel_glass")
    tri_front_cell, tri_back_cell : (t,) opening cell on each side, -1 if none
    cell_triangles_m : (c_t, 3, 3) triangles of the cells, wound to face into the room
    cell_of_triangle : (c_t,) cell of each
    cell_centroid_m : (k, 3), cell_area_m2 : (k,), cell_normal : (k, 3)
    cell_element : (k,) name of the aperture, surface or hole each cell belongs to
    cell_tau : (k,) τ at normal incidence of each cell's pane (1 for holes); cell_model (k,)
    """

    tracer: RayTracer
    tri_normal: np.ndarray
    tri_tau: np.ndarray
    tri_model: np.ndarray
    tri_front_cell: np.ndarray
    tri_back_cell: np.ndarray
    cell_triangles_m: np.ndarray
    cell_of_triangle: np.ndarray
    cell_centroid_m: np.ndarray
    cell_area_m2: np.ndarray
    cell_normal: np.ndarray
    cell_element: tuple
    cell_tau: np.ndarray
    cell_model: np.ndarray
    offset_m: float

    @property
    def n_cells(self) -> int:
        return len(self.cell_area_m2)


def hole_cells(scene: Scene, size_m: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Holes split into cells: (name, triangles (m, 3, 3) facing as the parent, cell ids (m,))."""
    out = []
    for s in scene.surfaces:
        parent = plane_frame(np.asarray(s.vertices, dtype=float))
        for k, h in enumerate(s.holes):
            v = np.asarray(h.vertices, dtype=float)
            poly = polygon_2d(parent, v)
            pieces = grid_pieces(poly, parent.to_2d(v), size_m)
            tris, ids = [], []
            for c, piece in enumerate(pieces):
                xy, tri = _triangulate(piece)
                a = xy[tri]
                e1, e2 = a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]
                signed = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
                tri = np.where((signed < 0)[:, None], tri[:, [0, 2, 1]], tri)[np.abs(signed) > 0]
                tris.append(parent.to_3d(xy)[tri])
                ids.append(np.full(len(tri), c))
            if tris:
                out.append((h.name or f"{s.name} hole {k + 1}", np.concatenate(tris), np.concatenate(ids)))
    return out


def daylight_scene(scene: Scene, patches: PatchSet, tau_patch: np.ndarray, size_m: float) -> DaylightScene:
    """Openings as cells, and a tracer that also sees hole cells (as fully clear panes)."""
    models = np.array([scene.materials[e.material].transmission_model for e in patches.elements])
    patch_model = models[patches.element]
    t = len(patches.triangles)
    tri_normal = patches.normal[patches.triangle_front_patch]
    tri_tau = tau_patch[patches.triangle_front_patch]
    tri_model = patch_model[patches.triangle_front_patch]
    # transmitting patches are cells; cell id = rank among transmitting patches
    transmitting = np.flatnonzero(tau_patch > 0)
    cell_of_patch = np.full(patches.n_patches, -1)
    cell_of_patch[transmitting] = np.arange(len(transmitting))
    tri_front_cell = cell_of_patch[patches.triangle_front_patch]
    back = patches.triangle_back_patch
    tri_back_cell = np.where(back >= 0, cell_of_patch[np.maximum(back, 0)], -1)

    entry = np.repeat(np.arange(patches.n_patches), np.diff(patches.patch_triangle_ptr))
    in_cell = cell_of_patch[entry] >= 0
    tri_idx = patches.patch_triangles[in_cell]
    cell_tris = patches.vertices_m[patches.triangles[tri_idx]]
    back_side = patches.side[entry[in_cell]] < 0
    cell_tris[back_side] = cell_tris[back_side][:, ::-1]
    cell_of_tri = cell_of_patch[entry[in_cell]]
    centroid = patches.centroid_m[transmitting]
    area = patches.area_m2[transmitting]
    normal = patches.normal[transmitting]
    names = [patches.elements[e].name for e in patches.element[transmitting]]
    cell_tau = [tau_patch[transmitting]]
    cell_model = [patch_model[transmitting]]

    vertices = [patches.vertices_m]
    triangles = [patches.triangles]
    n_v = len(patches.vertices_m)
    extra_normal, extra_cell = [], []
    k = len(transmitting)
    cell_tris_all, cell_of_tri_all = [cell_tris], [cell_of_tri]
    cent_all, area_all, normal_all = [centroid], [area], [normal]
    for name, tris, ids in hole_cells(scene, size_m):
        m = len(tris)
        vertices.append(tris.reshape(-1, 3))
        triangles.append(n_v + np.arange(3 * m).reshape(m, 3))
        n_v += 3 * m
        nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        tri_area = 0.5 * np.linalg.norm(nrm, axis=1)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        extra_normal.append(nrm)
        extra_cell.append(ids + k)
        n_cells = ids.max() + 1
        cell_tris_all.append(tris)
        cell_of_tri_all.append(ids + k)
        a_c = np.bincount(ids, weights=tri_area, minlength=n_cells)
        cen = np.stack(
            [
                np.bincount(ids, weights=tri_area * tris.mean(axis=1)[:, d], minlength=n_cells)
                for d in range(3)
            ],
            axis=1,
        )
        cent_all.append(cen / a_c[:, None])
        area_all.append(a_c)
        normal_all.append(nrm[np.searchsorted(ids, np.arange(n_cells))])
        names += [name] * n_cells
        cell_tau.append(np.ones(n_cells))
        cell_model.append(np.full(n_cells, "constant"))
        k += n_cells
    if extra_cell:
        en, ec = np.concatenate(extra_normal), np.concatenate(extra_cell)
        tri_normal = np.concatenate([tri_normal, en])
        tri_tau = np.concatenate([tri_tau, np.ones(len(ec))])
        tri_model = np.concatenate([tri_model, np.full(len(ec), "constant")])
        tri_front_cell = np.concatenate([tri_front_cell, ec])
        tri_back_cell = np.concatenate([tri_back_cell, np.full(len(ec), -1)])
    tracer = RayTracer(np.concatenate(vertices), np.concatenate(triangles))
    assert len(tri_normal) == tracer.n_triangles >= t
    return DaylightScene(
        tracer=tracer,
        tri_normal=tri_normal,
        tri_tau=tri_tau,
        tri_model=tri_model,
        tri_front_cell=tri_front_cell,
        tri_back_cell=tri_back_cell,
        cell_triangles_m=np.concatenate(cell_tris_all) if k else np.zeros((0, 3, 3)),
        cell_of_triangle=np.concatenate(cell_of_tri_all).astype(np.int64) if k else np.zeros(0, np.int64),
        cell_centroid_m=np.concatenate(cent_all) if k else np.zeros((0, 3)),
        cell_area_m2=np.concatenate(area_all) if k else np.zeros(0),
        cell_normal=np.concatenate(normal_all) if k else np.zeros((0, 3)),
        cell_element=tuple(names),
        cell_tau=np.concatenate(cell_tau),
        cell_model=np.concatenate(cell_model).astype(str),
        offset_m=ray_offset_m(patches.diagonal_m),
    )


def cell_polygons(triangles_m: np.ndarray, cell: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge each cell's pair of triangles (a, b, c) + (a, c, d) into the quad (a, b, c, d).

    Fewer, larger polygons make the contour integral cheaper (the shared diagonal cancels).
    returns (polygons (m, 4, 3), padded by repeating the last vertex; cell (m,))
    """
    order = np.argsort(cell, kind="stable")
    tri, cid = triangles_m[order], cell[order]
    counts = np.bincount(cid, minlength=cid.max() + 1 if len(cid) else 0)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
    pair = counts == 2
    t0, t1 = tri[first[pair]], tri[first[pair] + 1]
    merge = np.all(np.isclose(t0[:, 0], t1[:, 0]), axis=1) & np.all(np.isclose(t0[:, 2], t1[:, 1]), axis=1)
    merged_cells = np.flatnonzero(pair)[merge]
    quads = np.concatenate([t0[merge], t1[merge][:, 2:3]], axis=1)
    keep = ~np.isin(cid, merged_cells)
    rest = np.concatenate([tri[keep], tri[keep][:, 2:3]], axis=1)
    return np.concatenate([quads, rest]), np.concatenate([merged_cells, cid[keep]])


def trace_transmission(
    ds: DaylightScene, origins_m: np.ndarray, directions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Follow rays through glazing and holes until they leave the scene.

    returns (τ (m,): product of transmittances, 0 if an opaque surface blocks the ray;
    first_cell (m,): the first opening cell crossed against its front normal, -1 if none)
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
        cell = np.where(against, ds.tri_front_cell[t], ds.tri_back_cell[t])
        unset = (first[idx] < 0) & against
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
    tris, ct = cell_polygons(ds.cell_triangles_m, ds.cell_of_triangle)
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
        ok = first == c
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
    for name, f in zip(ds.cell_element, cell_flux_lm, strict=True):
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
    models = ds.cell_model[cells]
    for mdl in np.unique(models):
        sel = models == mdl
        out[sel] = transmittance(ds.cell_tau[cells[sel]], cos[sel], str(mdl))
    return out
