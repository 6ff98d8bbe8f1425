"""``settings.mesh = "adaptive"`` in the pipeline: the scene solved by hierarchical
radiosity, answered as the uniform pipeline answers (``engine.pipeline.Solution`` and its
result document), with the results on the leaf elements.

- **Mesh and solve**: ``hierarchical_radiosity`` with ``mesh="adaptive"``, roots of
  ``settings.patch_size_m``, leaves down to ``patch_size_m / 2**settings.mesh_levels``,
  both oracles' tolerances ``settings.mesh_tolerance`` × the scene's mean direct
  illuminance (``LINK_SHARE`` of it for links, ``SENSOR_SHARE`` for sensor links).
- **Luminaire groups**: each group's E₀ on the leaves, solved by push–pull on the final
  links (the system is linear in its sources, as in the uniform pipeline).
- **Sensors**: E₀ at each sensor point (``engine.direct``, as the uniform pipeline's
  sensors) plus the indirect gathered from the elements' exitance (``sensors``); the
  answer is deterministic (no Monte Carlo noise: ``noise_lx`` is 0).
- **Energy**: ``engine.energy.energy_balance`` on the leaf patches, with each leaf's
  escape and black-back-face fractions from hemisphere rays on its root patch (an
  estimate independent of the links), so the balance checks the links' transport.
- **Pictures**: the leaf ``PatchSet`` (``patchset``) is the solution's ``patches``: the
  views, maps, ``room.vtp`` and ``room.glb`` draw the leaves.

Not supported (``check_adaptive`` refuses them, naming ``settings.mesh``): daylight (a
sky), glazing or holes, colour, observers, an annual run, form-factor methods other than
the default, and surfaces whose patches are not parallelograms.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..formfactors import hemisphere_form_factors
from ..patches import PatchSet
from ..rays import RayTracer, ray_offset_m
from ..scene import ResolvedSettings, Scene
from ..sensors import sensor_layouts, stacked_sensors
from .direct import direct_at_points_lx, element_direct_lx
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
MAX_ROOTS = 4000
"""Most root patches an adaptive run starts from. Its first links come from the root
clusters (``clusters``), but every near pair of roots is still evaluated with contour form
factors and shadow rays; larger floors are not measured yet (docs/methods.md)."""


def adaptive_refusal(scene: Scene) -> str | None:
    """Why the adaptive mesh cannot solve ``scene`` (a sentence for ``settings.mesh``), or
    None: it models luminaires and opaque surfaces only."""
    from ..colour import is_coloured

    def refuse(what: str) -> str:
        return f"'adaptive' does not support {what}; use settings.mesh = 'uniform'"

    if scene.sky is not None:
        return refuse("daylight (the scene has a sky)")
    if scene.annual is not None:
        return refuse("annual runs (the scene has an annual block)")
    if is_coloured(scene):
        return refuse("colour (a coloured material or light)")
    if scene.observers:
        return refuse("glare observers")
    if scene.en17037 is not None:
        return refuse("the en17037 block")
    transmits = {k for k, m in scene.materials.items() if m.transmittance > 0}
    for s in scene.surfaces:
        if s.holes:
            return refuse(f"holes (surface {s.name!r})")
        if s.material in transmits or any(a.material in transmits for a in s.apertures):
            return refuse(f"glazing (a transmitting material on surface {s.name!r})")
    if scene.settings.form_factors != "hemisphere":
        return refuse(
            f"settings.form_factors = {scene.settings.form_factors!r} (it estimates its own form factors)"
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
    from ..direct import source_loss_lm
    from ..energy import energy_balance
    from ..pipeline import SensorResult
    from ..solve import SolveResult
    from ..sources.groups import SOURCE_LOSS_RAYS, Component, DirectLight, luminaire_groups

    check_adaptive(scene)
    times: dict = {}
    t0 = time.perf_counter()
    report("mesh", 0.0)
    try:
        sol = hierarchical_radiosity(scene, hierarchy_settings(settings, max_elements))
    except ValueError as exc:  # a surface whose pieces are not parallelograms
        raise SceneError(MESH_FIELD, f"'adaptive' {exc}") from exc
    times.update({f"{k}_s": v for k, v in sol.timings_s.items()})
    coarse = sol.patches
    tracer = RayTracer(coarse.vertices_m, coarse.triangles)
    offset = ray_offset_m(coarse.diagonal_m)
    f = sol.forest

    report("luminaire groups", 0.0)
    t = time.perf_counter()
    groups = luminaire_groups(scene)
    gather = sol.gather()
    names = list(groups)
    if len(names) == 1:  # the one group's E0 is the forest's own samples
        e0 = np.where(f.first_child < 0, element_direct_lx(f), 0.0)[:, None]
    else:
        e0 = columns([leaf_direct_lx(sol, groups[g], tracer, offset) for g in names], f.n)
    parts = [push_pull(f, gather, e0[:, k], settings.tolerance) for k in range(len(names))]
    b_groups = columns([p.exitance_lm_m2 for p in parts], f.n)
    ind_groups = columns([p.indirect_lx for p in parts], f.n)
    times["groups_s"] = time.perf_counter() - t

    report("sensors", 0.0)
    t = time.perf_counter()
    layouts = sensor_layouts(scene)
    pts, nrm, rows = stacked_sensors(layouts)
    e_point = columns([direct_at_points_lx(groups[g], pts, nrm, tracer, offset) for g in names], len(pts))
    link_tol = sol.oracle["direct_tolerance_lx"] * SENSOR_SHARE
    ind_point, sensor_links = gathered_indirect_lx(
        f, b_groups, pts, nrm, tracer, offset, link_tol, sol.clusters
    )
    per_group = e_point + ind_point
    total = per_group.sum(axis=1)
    results = [
        SensorResult(
            lay.name,
            lay.points_m,
            lay.normals,
            total[rows[lay.name]],
            np.zeros(len(lay.points_m)),
            None,
            lay.grid,
            luminaire_groups_lx={g: per_group[rows[lay.name], k] for k, g in enumerate(names)},
        )
        for lay in layouts
    ]
    times["sensors_s"] = time.perf_counter() - t

    report("energy", 0.0)
    t = time.perf_counter()
    lp = leaf_patch_set(f, sol.leaves, coarse)
    el = lp.source_element
    patches = lp.patches
    b = b_groups.sum(axis=1)[el]
    direct_patch = e0[el]
    h = direct_patch.sum(axis=1) + ind_groups.sum(axis=1)[el]
    transport = root_transport(coarse, tracer, settings)
    leaf_root = f.root_patch[el]
    rho = f.reflectance[el]
    components = []
    flux = escaped = back = 0.0

    seed = settings.seed
    for k, g in enumerate(names):
        lost = np.zeros(3)
        for src in groups[g]:
            esc, bk = source_loss_lm(src, coarse, tracer, SOURCE_LOSS_RAYS, seed)
            seed += 1
            lost += (src.flux_lm, esc, bk)
        flux, escaped, back = flux + lost[0], escaped + lost[1], back + lost[2]
        components.append(
            Component(
                g,
                "luminaires",
                direct_patch[:, k],
                e_point[:, k],
                np.zeros(patches.n_patches),
                *map(float, lost),
            )
        )
    direct = DirectLight(tuple(components), None, float(flux), float(escaped), float(back))
    energy = energy_balance(
        patches,
        LeafTransport(transport.escape_fraction[leaf_root], transport.backface_fraction[leaf_root]),
        direct,
        rho,
        np.zeros(patches.n_patches),
        b,
        h,
    )
    times["energy_s"] = time.perf_counter() - t
    times["total_s"] = time.perf_counter() - t0
    solve = SolveResult(b, int(sum(p.sweeps for p in parts)), float(settings.tolerance), "push_pull")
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
    return AdaptiveParts(patches, b, h, direct, results, energy, solve, counts, times, mesh_entry(sol), sol)


def root_transport(coarse: PatchSet, tracer: RayTracer, settings: ResolvedSettings):
    """Escape and black-back-face fractions of every root patch, by the uniform
    pipeline's cosine-weighted hemisphere rays (``settings.rays_per_patch`` per patch)."""
    return hemisphere_form_factors(coarse, tracer, settings.rays_per_patch, settings.seed)
