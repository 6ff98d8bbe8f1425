"""``settings.mesh = "adaptive"`` in the pipeline: the scene solved by hierarchical
radiosity, answered as the uniform pipeline answers (``engine.pipeline.Solution`` and its
result document), with the results on the leaf elements.

- **Mesh and solve**: ``hierarchical_radiosity`` with ``mesh="adaptive"``, roots of
  ``settings.patch_size_m``, leaves down to ``patch_size_m / 2**settings.mesh_levels``,
  both oracles' tolerances ``settings.mesh_tolerance`` × the scene's mean direct
  illuminance (``LINK_SHARE`` of it for links, ``SENSOR_SHARE`` for sensor links).
- **Source groups**: with a sky, "sky" (the vault and the ground it lights) and "sun"
  (the sun and the ground it lights), then each luminaire group; each group's E₀ on the
  leaves, solved by push–pull on the final links (the system is linear in its sources,
  as in the uniform pipeline).
- **Daylight** (``daylight``): E₀ at the elements' sample points from the sky and the sun
  through glazing and holes by the uniform pipeline's functions in their deterministic
  forms (cells of the root patch size), so the direct-light oracle refines along window
  edges and sun-patch edges, not along noise. Glazing elements reflect ρ and absorb the
  rest as far as the links go (what they transmit leaves the room: the energy balance
  counts τ_n of the light on them as escaping); holes are no elements (rays and links
  pass them).
- **Sensors**: E₀ at each sensor point (``engine.direct``; daylight by the same
  deterministic functions on 0.25 m opening cells, ``engine.daylight.OPENING_CELL_MIN_M``)
  plus the indirect gathered from the elements' exitance (``sensors``); the answer has no
  Monte Carlo noise (``noise_lx`` is the open-sky estimate's, 0 indoors). Under an
  overcast or uniform sky, the daylight factor and its split as the uniform pipeline's.
- **Energy**: ``engine.energy.energy_balance`` on the leaf patches, with each leaf's
  escape and black-back-face fractions from hemisphere rays on its root patch (an
  estimate independent of the links), so the balance checks the links' transport; with
  daylight, the flux entering through the openings is measured at the openings
  (``engine.daylight.opening_inflow_lm``), independently of the leaves' E₀.
- **Pictures**: the leaf ``PatchSet`` (``patchset``) is the solution's ``patches``: the
  views, maps, ``room.vtp`` and ``room.glb`` draw the leaves (a glazed leaf shows the
  daylight its root's opening cell lets in).

- **Colour** (``colour_bands``): the mesh and its links are built once on the photometric
  (CIE Y) scene; the solve runs once per band r, g, b on the same links with the band's
  reflectances and the sources scaled by their band factors, and every photometric output
  is the bands' Y combination (engine/colour.py), as in the uniform pipeline.

Not supported (``check_adaptive`` refuses them, naming ``settings.mesh``): glazing in a
two-sided surface and surfaces beyond a pane (the links stop at glazing, so light
reflected through a pane would be lost), tinted glazing (band transmittances that differ:
the daylight E₀ would differ per band), observers, the en17037 block, an annual run, form-factor methods other than the default, and surfaces whose patches are not
parallelograms (docs/methods.md, "The adaptive mesh in daylight").
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..colour import combine
from ..daylight import OPENING_CELL_MIN_M, daylight_scene
from ..errors import SceneError
from ..formfactors import hemisphere_form_factors
from ..geometry import plane_frame
from ..patches import PatchSet, build_patches
from ..rays import RayTracer, ray_offset_m
from ..scene import ResolvedSettings, Scene
from ..sensors import sensor_layouts, stacked_sensors
from ..sky import prepare_sky
from .daylight import SENSOR_CELL_POINTS, DaylightE0, daylight_at_points
from .direct import direct_at_points_lx, element_direct_lx, scene_sources
from .elements import MIDPOINTS
from .method import HierarchicalSolution, HierarchySettings, hierarchical_radiosity
from .patchset import leaf_patch_set
from .sensors import gathered_indirect_lx
from .solve import push_pull

LINK_SHARE = 1 / 25
"""Link tolerance [lm/m²] over the direct-light oracle's [lx]: 30 lx and 1.2 lm/m² for
the desk room of tests/engine/hierarchical (docs/methods.md)."""
SENSOR_SHARE = 1 / 100
"""Sensor-link tolerance [lx] over the direct-light oracle's [lx]: 0.29 lx for the desk
room (docs/methods.md: rms 0.127 % against 0.123 % at 0.1 lx, in 40 % less time)."""
MESH_FIELD = ("settings", "mesh")
BEYOND_GLAZING_M = 1e-6
"""A surface with a vertex this far behind a pane's plane, outside, is beyond it [m]."""
MAX_ROOTS = 4000
"""Most root patches an adaptive run starts from. Its first links come from the root
clusters (``clusters``), but every near pair of roots is still evaluated with contour form
factors and shadow rays; larger floors are not measured yet (docs/methods.md)."""


def adaptive_refusal(scene: Scene) -> str | None:
    """Why the adaptive mesh cannot solve ``scene`` (a sentence for ``settings.mesh``), or
    None: it models luminaires, a sky with its sun, opaque surfaces, one-sided glazing and
    holes (docs/methods.md, "The adaptive mesh in daylight")."""

    def refuse(what: str) -> str:
        return f"'adaptive' does not support {what}; use settings.mesh = 'uniform'"

    if scene.annual is not None:
        return refuse("annual runs (the scene has an annual block)")
    tinted = [
        k
        for k, m in scene.materials.items()
        if m.transmittance_rgb is not None and len(set(m.transmittance_rgb)) > 1
    ]
    if tinted:
        return refuse(f"tinted glazing (material {tinted[0]!r}: its bands' transmittances differ)")
    if scene.observers:
        return refuse("glare observers")
    if scene.en17037 is not None:
        return refuse("the en17037 block")
    glazing = glazing_refusal(scene)
    if glazing is not None:
        return refuse(glazing)
    if scene.settings.form_factors != "hemisphere":
        return refuse(
            f"settings.form_factors = {scene.settings.form_factors!r} (it estimates its own form factors)"
        )
    return None


def glazing_refusal(scene: Scene) -> str | None:
    """What of the scene's glazing the adaptive mesh cannot model, or None.

    Its links and sensor links stop at glazing (reflected light does not cross a pane), so
    it refuses glazing on a two-sided surface (an interior partition, lit from both sides)
    and reflecting surfaces beyond a pane (an obstruction outside a window, whose reflected
    light would enter through it): a surface with a vertex more than ``BEYOND_GLAZING_M``
    behind the plane of a pane, on its outer side."""
    transmits = {k for k, m in scene.materials.items() if m.transmittance > 0}
    panes = []
    for s in scene.surfaces:
        glazed = [a.vertices for a in s.apertures if a.material in transmits]
        if s.material in transmits:
            glazed.append(s.vertices)
        if glazed and s.two_sided:
            return f"glazing on a two-sided surface (surface {s.name!r})"
        if glazed:  # an aperture faces the way its surface does (into the room)
            panes.append((s.name, plane_frame(np.asarray(s.vertices, dtype=float))))
    for name, frame in panes:
        for s in scene.surfaces:
            depth = (np.asarray(s.vertices, dtype=float) - frame.origin_m) @ frame.normal
            if s.material not in transmits and depth.min() < -BEYOND_GLAZING_M:
                return (
                    f"surfaces outside glazing (surface {s.name!r} lies beyond the pane on "
                    f"{name!r}: its reflected light would enter through the pane)"
                )
    return None


def check_adaptive(scene: Scene) -> None:
    """SceneError at ``settings.mesh`` for what the adaptive mesh does not model (the
    scene document's validation says the same: engine.scene, ``Scene._adaptive_mesh``)."""
    reason = adaptive_refusal(scene)
    if reason is not None:
        raise SceneError(MESH_FIELD, reason)


def check_roots(n_roots: int) -> None:
    """SceneError at ``settings.patch_size_m`` beyond ``MAX_ROOTS`` root patches."""
    if n_roots > MAX_ROOTS:
        raise SceneError(
            ("settings", "patch_size_m"),
            f"'adaptive' links its {n_roots} root patches (more than {MAX_ROOTS}); "
            "raise settings.patch_size_m (the mesh refines below it)",
        )


def hierarchy_settings(settings: ResolvedSettings, max_elements: int | None = None) -> HierarchySettings:
    """The coarse-to-fine settings of a pipeline run (module doc); ``max_elements``: the
    bound on its leaf elements (the pipeline's ``ResourceLimits.max_patches``)."""
    return HierarchySettings(
        max_elements=max_elements,
        root_size_m=settings.patch_size_m,
        mesh="adaptive",
        max_level=settings.mesh_levels,
        direct_tolerance=settings.mesh_tolerance,
        link_tolerance=settings.mesh_tolerance * LINK_SHARE,
        tolerance=settings.tolerance,
    )


@dataclass(frozen=True)
class LeafTransport:
    """What ``engine.energy.energy_balance`` reads of form factors, per leaf patch:
    escape_fraction, backface_fraction (n,) [-]; no glazing (transmitted None)."""

    escape_fraction: np.ndarray
    backface_fraction: np.ndarray
    transmitted: None = None


def leaf_direct_lx(solution: HierarchicalSolution, sources, tracer: RayTracer, offset_m: float) -> np.ndarray:
    """(e,) E₀ [lx] of ``sources`` on every element, read at the leaves (the mean of each
    leaf's 2 × 2 midpoint samples, as ``direct.element_direct_lx``); 0 elsewhere."""
    f, leaves = solution.forest, solution.leaves
    pts = f.points_m(leaves, MIDPOINTS).reshape(-1, 3)
    nrm = np.repeat(f.normal[leaves], len(MIDPOINTS), axis=0)
    out = np.zeros(f.n)
    out[leaves] = (
        direct_at_points_lx(sources, pts, nrm, tracer, offset_m).reshape(len(leaves), -1).mean(axis=1)
    )
    return out


@dataclass(frozen=True)
class AdaptiveParts:
    """The pieces of an ``engine.pipeline.Solution`` on the adaptive mesh (n leaf patches):
    patches (the leaf PatchSet), exitance_lm_m2 (n,) [lm/m²], irradiance_lx (n,) [lx],
    direct (``DirectLight`` on the leaf patches and at the sensors), sensors
    (``SensorResult`` per set), energy, solve (push–pull sweeps), counts, times_s [s],
    mesh_entry (the result document's ``mesh`` section), hierarchy (the solution)."""

    patches: PatchSet
    exitance_lm_m2: np.ndarray
    irradiance_lx: np.ndarray
    direct: object
    sensors: list
    energy: object
    solve: object
    counts: dict
    times_s: dict
    mesh_entry: dict
    hierarchy: HierarchicalSolution
    colour: dict | None = None
    """The result document's ``colour`` section (coloured scenes only)."""
    band_apparent_luminance_cd_m2: np.ndarray | None = None
    """(3, n) apparent luminance per band r, g, b [cd/m²] (coloured scenes only)."""


def mesh_entry(solution: HierarchicalSolution) -> dict:
    """The result document's ``mesh`` section: the leaves per level and per surface, and
    the oracle tolerances used."""
    f, leaves = solution.forest, solution.leaves
    levels = np.bincount(f.level[leaves])
    element = solution.patches.element[f.root_patch[leaves]]
    per = np.bincount(element, minlength=len(solution.patches.elements))
    return {
        "kind": "adaptive",
        "root_elements": int((f.level == 0).sum()),
        "leaf_elements": len(leaves),
        "leaves_per_level": [int(x) for x in levels],
        "leaves_per_surface": {e.name: int(k) for e, k in zip(solution.patches.elements, per, strict=True)},
        "links": len(solution.links),
        "cluster_links": 0 if solution.cluster_links is None else len(solution.cluster_links),
        **{k: float(v) for k, v in solution.oracle.items()},
    }


def columns(arrays: list[np.ndarray], n: int) -> np.ndarray:
    """(n, len(arrays)): the (n,) arrays side by side, one per source group (none: (n, 0))."""
    return np.stack(arrays, axis=1) if arrays else np.zeros((n, 0))


def simulate_adaptive_parts(
    scene: Scene, settings: ResolvedSettings, report, max_elements: int | None = None
) -> AdaptiveParts:
    """Solve ``scene`` on the adaptive mesh (module doc); ``max_elements`` bounds its
    leaves (``hierarchy_settings``)."""
    from ..colour import group_factors, photometric, scale_direct
    from ..energy import energy_balance
    from ..pipeline import material_arrays, photometric_sensors
    from ..result import colour_entry
    from ..solve import SolveResult
    from ..sources.groups import DirectLight, luminaire_groups

    check_adaptive(scene)
    times: dict = {}
    t0 = time.perf_counter()
    report("mesh", 0.0)
    coarse = build_patches(scene, settings.patch_size_m)
    tracer = RayTracer(coarse.vertices_m, coarse.triangles)
    offset = ray_offset_m(coarse.diagonal_m)
    _, tau_coarse = material_arrays(scene, coarse)
    sky = prepare_sky(scene.sky, scene.north_deg) if scene.sky is not None else None
    ds = ds_sensors = None
    if sky is not None:  # elements: cells of the roots; sensors: the finest cells (module doc)
        ds = daylight_scene(scene, coarse, tau_coarse, settings.patch_size_m, tracer)
        ds_sensors = daylight_scene(scene, coarse, tau_coarse, OPENING_CELL_MIN_M, tracer)
    e0_at = None if sky is None else DaylightE0(ds, sky, scene_sources(scene), tracer, offset, settings.seed)
    try:
        sol = hierarchical_radiosity(
            scene, hierarchy_settings(settings, max_elements), direct_at_points=e0_at
        )
    except ValueError as exc:  # a surface whose pieces are not parallelograms
        raise SceneError(MESH_FIELD, f"'adaptive' {exc}") from exc
    times.update({f"{k}_s": v for k, v in sol.timings_s.items()})
    f = sol.forest

    report("source groups", 0.0)
    t = time.perf_counter()
    groups = luminaire_groups(scene)
    gather = sol.gather()
    names = (["sky", "sun"] if sky is not None else []) + list(groups)
    leaf_day = None
    lp = leaf_patch_set(f, sol.leaves, coarse)
    if len(names) == 1:  # the one group's E0 is the forest's own samples
        e0 = np.where(f.first_child < 0, element_direct_lx(f), 0.0)[:, None]
    else:
        lum = [leaf_direct_lx(sol, groups[g], tracer, offset) for g in groups]
        if sky is not None:
            leaf_day = leaf_daylight(sol, e0_at, lp)
            lum = [leaf_day["sky"], leaf_day["sun"], *lum]
        e0 = columns(lum, f.n)
    bands = colour_bands(scene, coarse, f, names)
    parts = [
        [push_pull(fc, gather, e0[:, k] * kc[k], settings.tolerance) for k in range(len(names))]
        for fc, kc in bands
    ]
    n_g = len(names)
    b_groups = columns([p.exitance_lm_m2 for band in parts for p in band], f.n)  # (e, bands × g)
    ind_groups = columns([p.indirect_lx for band in parts for p in band], f.n)
    times["groups_s"] = time.perf_counter() - t

    report("sensors", 0.0)
    t = time.perf_counter()
    layouts = sensor_layouts(scene)
    pts, nrm, rows = stacked_sensors(layouts)
    point_lum = [direct_at_points_lx(groups[g], pts, nrm, tracer, offset) for g in groups]
    day_s = None
    if sky is not None:
        day_s = daylight_at_points(ds_sensors, sky, pts, nrm, settings.seed + 1, SENSOR_CELL_POINTS)
        point_lum = [day_s.sky_part_lx, day_s.sun_part_lx, *point_lum]
    e_point = columns(point_lum, len(pts))
    link_tol = sol.oracle["direct_tolerance_lx"] * SENSOR_SHARE
    ind_point, sensor_links = np.zeros((0, b_groups.shape[1])), 0  # a scene without sensors
    if len(pts):
        ind_point, sensor_links = gathered_indirect_lx(
            f, b_groups, pts, nrm, tracer, offset, link_tol, sol.clusters
        )
    band_results = []
    for c, (_, kc) in enumerate(bands):
        ind = ind_point[:, c * n_g : (c + 1) * n_g]
        day_c = None if day_s is None else combine([day_s], [kc[0]])
        band_results.append(sensor_sets(layouts, rows, names, e_point * kc + ind, ind, day_c, sky))
    results = band_results[0] if len(bands) == 1 else photometric_sensors(band_results)
    times["sensors_s"] = time.perf_counter() - t

    report("energy", 0.0)
    t = time.perf_counter()
    el = lp.source_element
    patches = lp.patches
    direct_patch = e0[el]
    transport = root_transport(coarse, tracer, settings)
    leaf_root = f.root_patch[el]
    tau = tau_coarse[leaf_root]
    n_day = 2 if sky is not None else 0
    components, lost = luminaire_components(
        groups,
        coarse,
        tracer,
        settings.seed,
        direct_patch[:, n_day:],
        e_point[:, n_day:],
        patches.area_m2 * tau,
    )
    daylight = None
    if sky is not None:
        daylight = leaf_daylight_light(ds, sky, settings, leaf_day, el, leaf_root, day_s, patches.n_patches)
        components = [*daylight_components(daylight, patches.n_patches), *components]
    white = DirectLight(tuple(components), daylight, *lost)
    escape = LeafTransport(transport.escape_fraction[leaf_root], transport.backface_fraction[leaf_root])
    band_b, band_h, band_direct, band_energy = [], [], [], []
    for c, (fc, kc) in enumerate(bands):
        cols = slice(c * n_g, (c + 1) * n_g)
        band_b.append(b_groups[:, cols].sum(axis=1)[el])
        band_h.append((direct_patch * kc).sum(axis=1) + ind_groups[:, cols].sum(axis=1)[el])
        band_direct.append(white if len(bands) == 1 else scale_direct(white, group_factors(scene), c))
        band_energy.append(
            energy_balance(patches, escape, band_direct[-1], fc.reflectance[el], tau, band_b[-1], band_h[-1])
        )
    colour = band_apparent = None
    if len(bands) == 1:
        b, h, direct, energy = band_b[0], band_h[0], white, band_energy[0]
    else:
        b, h, direct, energy = (photometric(x) for x in (band_b, band_h, band_direct, band_energy))
        colour = colour_entry(patches, band_b, band_h)
        band_apparent = np.stack(
            [
                (bc + (d.daylight.transmitted_exitance_lm_m2 if d.daylight is not None else 0.0)) / np.pi
                for bc, d in zip(band_b, band_direct, strict=True)
            ]
        )
    times["energy_s"] = time.perf_counter() - t
    times["total_s"] = time.perf_counter() - t0
    solve = SolveResult(
        b, int(sum(p.sweeps for band in parts for p in band)), float(settings.tolerance), "push_pull"
    )
    counts = {
        "patches": patches.n_patches,
        "triangles": len(patches.triangles),
        "mesh": "adaptive",
        "root_elements": coarse.n_patches,
        "leaf_elements": sol.n_elements,
        "deepest_level": int(f.level[sol.leaves].max(initial=0)),
        "links": len(sol.links),
        "cluster_links": 0 if sol.cluster_links is None else len(sol.cluster_links),
        "sensor_points": len(pts),
        "sensor_links": int(sensor_links),
        "form_factor_rays": int(transport.rays),
    }
    if len(bands) > 1:
        counts["colour_bands"] = len(bands)
    return AdaptiveParts(
        patches,
        b,
        h,
        direct,
        results,
        energy,
        solve,
        counts,
        times,
        mesh_entry(sol),
        sol,
        colour,
        band_apparent,
    )


def colour_bands(scene: Scene, coarse: PatchSet, forest, names: list) -> list:
    """Per colour band, (the forest with the band's reflectances, (g,) band factors k_c of
    the source groups ``names``) (engine/colour.py: the solve runs once per band on the
    same links, the sources scaled by k_c); one entry, the forest itself and ones, for a
    grey scene."""
    from ..colour import BANDS, band_scene, group_factors, is_coloured
    from ..pipeline import material_arrays

    if not is_coloured(scene):
        return [(forest, np.ones(len(names)))]
    factors = group_factors(scene)
    out = []
    for c in range(len(BANDS)):
        rho = material_arrays(band_scene(scene, c), coarse)[0][forest.root_patch]
        out.append((dataclasses.replace(forest, reflectance=rho), np.array([factors[n][c] for n in names])))
    return out


def leaf_daylight(solution: HierarchicalSolution, e0_at: DaylightE0, lp) -> dict:
    """Daylight on every leaf, each (e,) and 0 off the leaves: "sky" and "sun" [lx] (each
    with the ground it lights, the source groups) and "not_via" [lx] (what did not come
    through an opening).

    The sky and the ground: the mean of each leaf's 2 × 2 midpoint samples (as
    ``element_direct_lx``; the points the mesh was sampled at). The sun: its sunlit
    fraction integrated over the leaf (``engine.daylight.patch_sun_lx`` on the leaf
    patches ``lp``, area-weighted per leaf): four point samples would put a sun-patch edge
    that runs along a row of leaves on the same side of every one of them."""
    from ..daylight import patch_sun_lx

    f, leaves = solution.forest, solution.leaves
    pts = f.points_m(leaves, MIDPOINTS).reshape(-1, 3)
    nrm = np.repeat(f.normal[leaves], len(MIDPOINTS), axis=0)
    day = e0_at.parts(pts, nrm)
    sun_points = day.sun_lx - day.sun_via_lx
    sun, sun_via = patch_sun_lx(e0_at.ds, e0_at.sky, lp.patches)
    a = lp.patches.area_m2
    area = np.bincount(lp.leaf, weights=a, minlength=len(leaves))

    def per_leaf(x):
        return np.bincount(lp.leaf, weights=a * x, minlength=len(leaves)) / area

    out = {}
    for key, value, integrated in (
        ("sky", day.sky_part_lx, 0.0),
        ("sun", day.sun_part_lx - day.sun_lx, per_leaf(sun)),
        ("not_via", day.not_via_openings_lx - sun_points, per_leaf(sun - sun_via)),
    ):
        out[key] = np.zeros(f.n)
        out[key][leaves] = value.reshape(len(leaves), -1).mean(axis=1) + integrated
    return out


def leaf_daylight_light(ds, sky, settings, leaf_day: dict, el, leaf_root, day_s, n: int):
    """The run's ``engine.sources.daylight.Daylight`` on the n leaf patches (``el``: each
    patch's leaf element, ``leaf_root``: its root patch): direct daylight per group, the
    part not through an opening, the sensors' daylight ``day_s``, and the flux entering
    each opening measured at the openings (``opening_inflow_lm``, the uniform run's
    independent estimate) [lm]; a glazed patch's transmitted exitance is its root cell's."""
    from ..daylight import opening_inflow_lm, per_opening_lm
    from ..sources.daylight import Daylight

    cell_flux = opening_inflow_lm(ds, sky, settings.seed + 2)
    transmitted = np.zeros(n)
    cell = ds.patch_cell[leaf_root]
    glazed = np.flatnonzero(cell >= 0)
    transmitted[glazed] = cell_flux[cell[glazed]] / ds.cell_area_m2[cell[glazed]]
    return Daylight(
        sky,
        leaf_day["sky"][el],
        leaf_day["sun"][el],
        leaf_day["not_via"][el],
        day_s,
        per_opening_lm(ds, cell_flux),
        transmitted,
    )


def daylight_components(day, n: int) -> list:
    """The "sky" and "sun" source groups (``engine.sources.groups.Component``) of a
    daylight run on n patches."""
    from ..sources.groups import Component

    zero = np.zeros(n)
    return [
        Component("sky", "sky", day.sky_patches_lx, day.sensors.sky_part_lx, zero),
        Component("sun", "sun", day.sun_patches_lx, day.sensors.sun_part_lx, zero),
    ]


def luminaire_components(groups: dict, coarse, tracer, seed: int, e_patch, e_point, area_tau_m2):
    """Per luminaire group a ``Component`` (E₀ on the n patches ``e_patch`` (n, g) and at
    the sensors ``e_point`` (k, g) [lx]), and the totals (flux, escaped, back-face) [lm].

    Luminaire rays stop at glazing (``tracer``, as the links do): what a pane transmits
    of the direct light on it, τ_n A E₀ (``area_tau_m2`` (n,) [m²]), leaves the room, so
    it is the group's through-glazing flux and is added to its escaped flux."""
    from ..direct import source_loss_lm
    from ..sources.groups import SOURCE_LOSS_RAYS, Component

    components = []
    total = np.zeros(3)
    for k, g in enumerate(groups):
        lost = np.zeros(3)
        for src in groups[g]:
            esc, bk = source_loss_lm(src, coarse, tracer, SOURCE_LOSS_RAYS, seed)
            seed += 1
            lost += (src.flux_lm, esc, bk)
        through = area_tau_m2 * e_patch[:, k]
        lost[1] += through.sum()
        total += lost
        components.append(
            Component(g, "luminaires", e_patch[:, k], e_point[:, k], through, *map(float, lost))
        )
    return components, tuple(float(x) for x in total)


def sensor_sets(layouts, rows, names, per_group, indirect, day_s, sky) -> list:
    """``engine.pipeline.SensorResult`` per layout from the per-group illuminance
    (k, groups) [lx] (direct + ``indirect`` gathered from the leaves); with a sky, the
    daylight illuminance and, under an overcast or uniform sky, the daylight factor and
    its components as the uniform pipeline defines them (``engine.pipeline.sensor_results``:
    sky component from the vault alone, externally reflected from the ground, internally
    reflected from the leaves; reflected light does not cross glazing here)."""
    from ..pipeline import DAYLIGHT_FACTOR_SKIES, SensorResult

    total = per_group.sum(axis=1)
    n_day = 2 if sky is not None else 0
    noise = day_s.noise_lx if day_s is not None else np.zeros(len(total))
    df = sc = erc = irc = daylight_lx = None
    if sky is not None:
        daylight_lx = per_group[:, 0] + per_group[:, 1]
        if sky.kind in DAYLIGHT_FACTOR_SKIES:
            e_h = sky.horizontal_illuminance_lx
            sc = 100.0 * day_s.sky_lx / e_h
            erc = 100.0 * day_s.ground_lx / e_h
            irc = 100.0 * indirect[:, 0] / e_h
            df = 100.0 * per_group[:, 0] / e_h

    def cut(x, sl):
        return None if x is None else x[sl]

    return [
        SensorResult(
            lay.name,
            lay.points_m,
            lay.normals,
            total[rows[lay.name]],
            noise[rows[lay.name]],
            cut(df, rows[lay.name]),
            lay.grid,
            cut(sc, rows[lay.name]),
            externally_reflected_component_pct=cut(erc, rows[lay.name]),
            internally_reflected_component_pct=cut(irc, rows[lay.name]),
            daylight_lx=cut(daylight_lx, rows[lay.name]),
            luminaire_groups_lx={g: per_group[rows[lay.name], k] for k, g in enumerate(names) if k >= n_day},
        )
        for lay in layouts
    ]


def root_transport(coarse: PatchSet, tracer: RayTracer, settings: ResolvedSettings):
    """Escape and black-back-face fractions of every root patch, by the uniform
    pipeline's cosine-weighted hemisphere rays (``settings.rays_per_patch`` per patch)."""
    return hemisphere_form_factors(coarse, tracer, settings.rays_per_patch, settings.seed)
