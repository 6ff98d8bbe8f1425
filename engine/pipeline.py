"""The pipeline: Scene -> PatchSet -> FormFactors -> E₀ -> B -> sensors -> result.

Orchestration only: the steps live in their modules (``engine.sources.groups`` for the
direct light of each source group, ``engine.sources.daylight`` for daylight,
``engine.energy`` for the energy accounting; docs/design.md, "Dataflow").

``simulate`` strings the pure steps together. The geometry-only steps (patches, form
factors, sensor layouts, gather rays) are fetched from a ``GeometryCache`` when the
geometry and ray settings are unchanged.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .cache import GeometryArtefact, GeometryCache, geometry_key
from .colour import Y_WEIGHTS
from .daylight import DaylightScene, daylight_scene
from .energy import Energy, energy_balance
from .errors import CancelledError, ResourceLimitError, SceneError
from .formfactors import FormFactors, exact_form_factors, hemisphere_form_factors
from .glare.en17037 import with_en17037
from .glare.evaluate import with_observers
from .hemicube import hemicube_form_factors
from .patches import PatchSet, build_patches
from .rays import RayTracer
from .scene import ResolvedSettings, Scene
from .sensors import GridLayout, SensorLayout, gather_weights, sensor_layouts, stacked_sensors
from .solve import BLOCK_SOLVERS, ArrivalOperator, SolveResult, solve_radiosity
from .sources.daylight import Daylight
from .sources.groups import Component, DirectLight, direct_key, direct_light, luminaire_groups

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class ResourceLimits:
    """Refuse work beyond these sizes (the service sets them)."""

    max_patches: int | None = None
    max_rays: int | None = None


@dataclass(frozen=True)
class SensorResult:
    """One sensor set's answer. Arrays have one row per point, in the given order."""

    name: str
    points_m: np.ndarray
    normals: np.ndarray
    illuminance_lx: np.ndarray
    noise_lx: np.ndarray
    daylight_factor_pct: np.ndarray | None
    grid: GridLayout | None
    sky_component_pct: np.ndarray | None = None
    externally_reflected_component_pct: np.ndarray | None = None
    internally_reflected_component_pct: np.ndarray | None = None
    daylight_lx: np.ndarray | None = None
    """Illuminance from daylight alone (sky, ground, sun and their interreflection) [lx]."""
    luminaire_groups_lx: dict = field(default_factory=dict)
    """Illuminance from each luminaire group alone [lx], by group name."""
    band_illuminance_lx: np.ndarray | None = None
    """(3, k) illuminance per colour band r, g, b [lx] (coloured scenes only; the
    photometric ``illuminance_lx`` is their CIE Y combination, engine/colour.py)."""


@dataclass(frozen=True)
class Solution:
    """A solved scene."""

    scene: Scene
    settings: ResolvedSettings
    patches: PatchSet
    exitance_lm_m2: np.ndarray
    irradiance_lx: np.ndarray
    direct_lx: np.ndarray
    sensors: tuple[SensorResult, ...]
    energy: Energy
    solve: SolveResult
    document: dict = field(repr=False)
    direct: DirectLight | None = field(default=None, repr=False)
    observers: tuple = field(default=(), repr=False)
    """Glare at each observer (``engine.glare.evaluate.ObserverGlare``), in scene order."""
    band_apparent_luminance_cd_m2: np.ndarray | None = field(default=None, repr=False)
    """(3, n) apparent luminance per colour band r, g, b [cd/m²] (coloured scenes only;
    ``apparent_luminance_cd_m2`` is their CIE Y combination), for RGB pictures."""
    mesh: object | None = field(default=None, repr=False)
    """The ``engine.hierarchical.HierarchicalSolution`` of an adaptive mesh (its leaves are
    ``patches``), for drawing the mesh; None on the uniform mesh."""

    @property
    def luminance_cd_m2(self) -> np.ndarray:
        """Patch luminance L = B / π [cd/m²] (reflected light)."""
        return self.exitance_lm_m2 / np.pi

    @property
    def apparent_luminance_cd_m2(self) -> np.ndarray:
        """What a viewer in the room sees [cd/m²]: B / π, plus for glazing the daylight it
        lets in as a diffuse equivalent (transmitted exitance / π)."""
        day = self.direct.daylight if self.direct is not None else None
        if day is None:
            return self.luminance_cd_m2
        return (self.exitance_lm_m2 + day.transmitted_exitance_lm_m2) / np.pi


def progress_reporter(progress: Progress | None, cancel: Callable[[], bool] | None) -> Progress:
    """A report(stage, fraction) that raises CancelledError when cancel() says so, then
    passes the report on to ``progress`` (if any)."""

    def report(stage: str, fraction: float) -> None:
        if cancel is not None and cancel():
            raise CancelledError(f"cancelled during {stage}")
        if progress is not None:
            progress(stage, fraction)

    return report


def geometry_patches(
    scene: Scene, settings: ResolvedSettings, limits: ResourceLimits | None = None
) -> tuple[PatchSet, tuple[SensorLayout, ...]]:
    """The scene's patches and sensor layouts, refused (ResourceLimitError) beyond
    ``limits``: patches, and rays (form-factor rays of every patch and sensor rays)."""
    patches = build_patches(scene, settings.patch_size_m)
    layouts = tuple(sensor_layouts(scene))
    n_sensors = sum(len(lay.points_m) for lay in layouts)
    limits = limits or ResourceLimits()
    if limits.max_patches is not None and patches.n_patches > limits.max_patches:
        raise ResourceLimitError(
            f"the scene needs {patches.n_patches} patches, more than the limit {limits.max_patches}; "
            "raise settings.patch_size_m",
            limit="patches",
            requested=patches.n_patches,
            allowed=limits.max_patches,
        )
    rays = patches.n_patches * settings.form_factor_rays_per_patch + n_sensors * settings.sensor_rays
    if limits.max_rays is not None and rays > limits.max_rays:
        raise ResourceLimitError(
            f"the scene needs {rays} rays, more than the limit {limits.max_rays}; "
            "lower settings.rays_per_patch (settings.hemicube_resolution for the hemicube) "
            "or settings.sensor_rays",
            limit="rays",
            requested=rays,
            allowed=limits.max_rays,
        )
    return patches, layouts


def _tracers(scene: Scene, settings: ResolvedSettings, patches: PatchSet) -> tuple[RayTracer, DaylightScene]:
    """The patches' ray tracer and its glazing-aware wrapper (rays cross panes with τ)."""
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    _, tau = material_arrays(scene, patches)
    return tracer, daylight_scene(scene, patches, tau, settings.patch_size_m, tracer)


def form_factor_rows(
    scene: Scene,
    settings: ResolvedSettings,
    patches: PatchSet,
    rows: slice,
    progress: Progress | None = None,
) -> FormFactors:
    """Rows ``rows`` of the scene's hemisphere form factors (one block of a build split over
    several workers, service.executors.dask): bit for bit those rows of ``build_geometry``'s
    matrix, whatever the split (engine.formfactors.hemisphere_form_factors, ``rows``).

    patches : from ``geometry_patches`` of the same scene and settings"""
    if settings.form_factors != "hemisphere":
        raise ValueError(f"row blocks are for hemisphere form factors, not {settings.form_factors!r}")
    tracer, through = _tracers(scene, settings, patches)
    return hemisphere_form_factors(
        patches, tracer, settings.rays_per_patch, settings.seed, progress=progress, through=through, rows=rows
    )


def cached_geometry(
    scene: Scene,
    settings: ResolvedSettings,
    cache: GeometryCache | None = None,
    progress: Progress | None = None,
) -> GeometryArtefact:
    """The scene's geometry artefact from ``cache`` (an engine.cache.GeometryCache), else
    built by ``build_geometry`` (and put there when a cache is given)."""
    art = cache.get(geometry_key(scene, settings)) if cache is not None else None
    if art is None:
        art = build_geometry(scene, settings, progress=progress)
        if cache is not None:
            cache.put(art)
    return art


def build_geometry(
    scene: Scene,
    settings: ResolvedSettings,
    limits: ResourceLimits | None = None,
    progress: Progress | None = None,
    *,
    built_patches: tuple[PatchSet, tuple[SensorLayout, ...]] | None = None,
    form_factors: FormFactors | None = None,
) -> GeometryArtefact:
    """Patches, form factors, sensor layouts and gather weights (geometry, and the glazing's
    τ: rays cross panes with it).

    ``built_patches`` (``geometry_patches``'s answer) and ``form_factors`` (its row blocks
    assembled, engine.formfactors.assemble_row_blocks) when already built elsewhere: used
    as they are, not built again."""
    report = progress or (lambda stage, fraction: None)
    check_form_factor_method(scene, settings)
    times = {}
    t = time.perf_counter()
    report("patches", 0.0)
    patches, layouts = (
        built_patches if built_patches is not None else geometry_patches(scene, settings, limits)
    )
    times["patches_s"] = time.perf_counter() - t
    tracer, through = _tracers(scene, settings, patches)
    t = time.perf_counter()
    if form_factors is not None:
        if form_factors.matrix.shape != (patches.n_patches, patches.n_patches):
            raise ValueError(
                f"form factors of shape {form_factors.matrix.shape} for {patches.n_patches} patches"
            )
        ff = form_factors
    elif settings.form_factors == "exact":
        ff = exact_form_factors(patches, tracer, progress=report)
    elif settings.form_factors == "hemicube":
        ff = hemicube_form_factors(
            patches, tracer, settings.hemicube_resolution, progress=report, through=through
        )
    elif settings.form_factors == "hemicube_raster":
        from .hemicube.raster import hemicube_raster_form_factors  # pulls VTK

        ff = hemicube_raster_form_factors(patches, settings.hemicube_resolution, progress=report)
    else:
        ff = hemisphere_form_factors(
            patches, tracer, settings.rays_per_patch, settings.seed, progress=report, through=through
        )
    times["form_factors_s"] = time.perf_counter() - t
    t = time.perf_counter()
    report("sensor rays", 0.0)
    pts, nrm, _ = stacked_sensors(layouts)
    gather = gather_weights(patches, tracer, pts, nrm, settings.sensor_rays, settings.seed, through=through)
    times["sensor_rays_s"] = time.perf_counter() - t
    return GeometryArtefact(
        geometry_key(scene, settings), patches, ff, layouts, gather, times, tracer, through
    )


def check_form_factor_method(scene: Scene, settings: ResolvedSettings) -> None:
    """SceneError at settings.form_factors where the method cannot handle the scene: the
    raster hemicube records only the first surface each pixel sees, so it cannot carry
    light through glazing (a material with transmittance > 0) or holes."""
    if settings.form_factors != "hemicube_raster":
        return
    transmits = {k for k, m in scene.materials.items() if m.transmittance > 0}
    crossing = any(
        s.holes or s.material in transmits or any(a.material in transmits for a in s.apertures)
        for s in scene.surfaces
    )
    if crossing:
        raise SceneError(
            ("settings", "form_factors"),
            "'hemicube_raster' draws only what each patch sees first and cannot carry light "
            "through glazing or holes; use 'hemicube' (ray-cast) or 'hemisphere'",
        )


def material_arrays(scene: Scene, patches: PatchSet) -> tuple[np.ndarray, np.ndarray]:
    """Per-patch reflectance and transmittance [-] from the scene's current materials."""
    rho = np.array([scene.materials[e.material].reflectance for e in patches.elements])
    tau = np.array([scene.materials[e.material].transmittance for e in patches.elements])
    return rho[patches.element], tau[patches.element]


def glazing_tracer(scene: Scene, art: GeometryArtefact) -> DaylightScene:
    """The artefact's glazing-aware tracer (openings, holes, τ per triangle), built once."""
    if art.through is None:
        _, tau = material_arrays(scene, art.patches)
        ds = daylight_scene(scene, art.patches, tau, scene.settings.resolved().patch_size_m, art.ray_tracer())
        object.__setattr__(art, "through", ds)
    return art.through


def simulate(
    scene: Scene,
    *,
    cache: GeometryCache | None = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    limits: ResourceLimits | None = None,
    on_exitance: ExitanceCallback | None = None,
) -> Solution:
    """Solve a scene end to end.

    The system is linear in its sources, so it is solved once per source group (the sky
    with its ground, the sun with its ground, each luminaire group) on one geometry; the
    total is their sum, and every sensor set reports each part.

    ``on_exitance(preview)``: with the ``southwell`` solver, handed an ``ExitancePreview``
    (the photometric exitance shot so far over all groups and bands) each time the
    solver reports progress (every 5 % of a solve's unshot flux); for intermediate
    pictures (``engine.render.preview``). The other solvers do not call it.
    """
    from .colour import is_coloured
    from .result import result_document

    if scene.settings.mesh == "adaptive":
        return simulate_adaptive(scene, progress=progress, cancel=cancel, limits=limits)
    if is_coloured(scene):
        return simulate_bands(
            scene, cache=cache, progress=progress, cancel=cancel, limits=limits, on_exitance=on_exitance
        )
    report = progress_reporter(progress, cancel)
    settings = scene.settings.resolved()
    t_start = time.perf_counter()
    key = geometry_key(scene, settings)
    art = cache.get(key) if cache is not None else None
    reused = art is not None
    if art is None:
        art = build_geometry(scene, settings, limits, report)
        if cache is not None:
            cache.put(art)
    times = dict(art.build_seconds) if not reused else {"geometry_cache_hit_s": time.perf_counter() - t_start}
    patches, ff = art.patches, art.form_factors
    rho, tau = material_arrays(scene, patches)
    sensor_pts, sensor_nrm, _ = stacked_sensors(art.layouts)

    report("direct light", 0.0)
    t = time.perf_counter()
    dkey = direct_key(scene, art.key)
    direct = cache.get_extra(dkey) if cache is not None else None
    if direct is None:
        ds = glazing_tracer(scene, art)
        direct = direct_light(scene, settings, ds, patches, tau, sensor_pts, sensor_nrm, report)
        if cache is not None:
            cache.put_extra(dkey, direct)
    e0, day = direct.patches_lx, direct.daylight
    times["direct_s"] = time.perf_counter() - t

    report("solve", 0.0)
    t = time.perf_counter()
    arrival = arrival_for(settings.solver, ff, patches.area_m2, cache, art.key)
    watch = _Watcher(on_exitance, scene, patches, 1.0)
    parts = solve_components(direct.components, arrival, rho, patches.area_m2, settings, report, watch)
    b = sum((p.exitance_lm_m2 for p in parts), np.zeros(patches.n_patches))
    sol = SolveResult(
        b,
        int(sum(p.iterations for p in parts)),
        float(max((p.residual for p in parts), default=0.0)),
        settings.solver,
    )
    known = [p.irradiance_lx for p in parts if p.irradiance_lx is not None]  # K B of each part
    h = e0 + (sum(known) if len(known) == len(parts) and known else arrival @ b)
    times["solve_s"] = time.perf_counter() - t

    t = time.perf_counter()
    results = sensor_results(art, direct, parts, b)
    times["sensors_s"] = time.perf_counter() - t

    report("energy", 0.0)
    energy = energy_balance(patches, ff, direct, rho, tau, b, h)
    times["total_s"] = time.perf_counter() - t_start
    counts = {
        "patches": patches.n_patches,
        "triangles": len(patches.triangles),
        "form_factor_rays": ff.rays,
        "sensor_points": len(sensor_pts),
        "sensor_rays": len(sensor_pts) * art.gather.rays_per_sensor,
        "geometry_reused": reused,
    }
    doc = result_document(scene, settings, patches, results, energy, sol, h, b, counts, times, day)
    solution = Solution(scene, settings, patches, b, h, e0, tuple(results), energy, sol, doc, direct)
    solution = with_observers(solution, lambda: glazing_tracer(scene, art), report)
    solution = with_en17037(solution, lambda: glazing_tracer(scene, art))
    report("done", 1.0)
    return solution


def simulate_adaptive(
    scene: Scene,
    *,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    limits: ResourceLimits | None = None,
) -> Solution:
    """``settings.mesh = "adaptive"``: the scene solved by coarse-to-fine form factors
    (``engine.hierarchical.simulate``), answered as ``simulate`` answers, with the leaf
    elements as the solution's patches (docs/methods.md, "Hierarchical radiosity")."""
    from .hierarchical.simulate import check_adaptive, check_roots, simulate_adaptive_parts
    from .result import result_document

    report = progress_reporter(progress, cancel)
    settings = scene.settings.resolved()
    check_adaptive(scene)
    roots, _ = geometry_patches(scene, settings, limits)  # within the limits
    check_roots(roots.n_patches)
    parts = simulate_adaptive_parts(scene, settings, report, (limits or ResourceLimits()).max_patches)
    doc = result_document(
        scene, settings, parts.patches, parts.sensors, parts.energy, parts.solve,
        parts.irradiance_lx, parts.exitance_lm_m2, parts.counts, parts.times_s, parts.direct.daylight,
    )  # fmt: skip
    doc["mesh"] = parts.mesh_entry
    if parts.colour is not None:
        doc["colour"] = parts.colour
    solution = Solution(
        scene, settings, parts.patches, parts.exitance_lm_m2, parts.irradiance_lx, parts.direct.patches_lx,
        tuple(parts.sensors), parts.energy, parts.solve, doc, parts.direct, mesh=parts.hierarchy,
        band_apparent_luminance_cd_m2=parts.band_apparent_luminance_cd_m2,
    )  # fmt: skip
    report("done", 1.0)
    return solution


@dataclass(frozen=True)
class ExitancePreview:
    """An intermediate answer of a progressive (Southwell) solve, for a converging picture.

    scene, patches: what is solved; exitance_lm_m2 (n,): the photometric exitance shot so
    far, summed over the source groups (and colour bands) solved so far [lm/m²]; fraction:
    of the current solve's unshot flux shot [-]; step: how many previews came before."""

    scene: Scene
    patches: PatchSet
    exitance_lm_m2: np.ndarray
    fraction: float
    step: int


ExitanceCallback = Callable[[ExitancePreview], None]


class _Watcher:
    """Turns the solver's ``on_exitance(fraction, x)`` of one group's solve into previews
    of the running total: ``start(base)`` before each solve, with the exitance of the solves
    done so far [lm/m²]; ``weight`` the band's photometric weight (1 for grey)."""

    def __init__(self, callback: ExitanceCallback | None, scene: Scene, patches: PatchSet, weight: float):
        self.callback, self.scene, self.patches, self.weight = callback, scene, patches, weight
        self.base = np.zeros(patches.n_patches)
        self.step = 0

    def __bool__(self) -> bool:
        return self.callback is not None

    def start(self, base: np.ndarray) -> None:
        self.base = base

    def __call__(self, fraction: float, exitance_lm_m2: np.ndarray) -> None:
        total = self.base + self.weight * exitance_lm_m2
        self.callback(ExitancePreview(self.scene, self.patches, total, float(fraction), self.step))
        self.step += 1


def arrival_for(solver: str, ff, area_m2: np.ndarray, cache: GeometryCache | None, key: str):
    """The arrival operator K the solver needs: for the block solvers (``gmres``,
    ``jacobi``: ``engine.solve.BLOCK_SOLVERS``) applied from F without forming it
    (``engine.solve.ArrivalOperator``: no copy of F); for the others K as a CSR matrix,
    kept in the cache beside the geometry."""
    if solver in BLOCK_SOLVERS:
        return ArrivalOperator(ff.matrix, area_m2)
    akey = "arrival:" + key
    arrival = cache.get_extra(akey) if cache is not None else None
    if arrival is None:
        arrival = ff.arrival_operator(area_m2)
        if cache is not None:
            cache.put_extra(akey, arrival)
    return arrival


def solve_components(
    components, arrival, rho, area_m2, settings, progress=None, watch: _Watcher | None = None
) -> list[SolveResult]:
    """One radiosity solve per source group (zero light gives zero exitance, unsolved).

    ``arrival``: K as a CSR matrix or an ``engine.solve.ArrivalOperator`` (``BLOCK_SOLVERS`` only).
    ``progress``: the ``southwell`` solver reports the fraction of unshot flux shot of each
    group's solve through it (stage "solve"); ``watch``: hears its intermediate exitance
    (see ``simulate``'s ``on_exitance``)."""
    lit = [k for k, c in enumerate(components) if np.any(c.patches_lx)]
    if settings.solver in BLOCK_SOLVERS and lit:  # every group in one block of sweeps
        rho = np.asarray(rho, dtype=float)
        rhs = np.stack([rho * components[k].patches_lx for k in lit], axis=1)
        solved = dict(
            zip(
                lit,
                BLOCK_SOLVERS[settings.solver](
                    arrival, rho, rhs, settings.tolerance, settings.max_iterations
                ),
                strict=True,
            )
        )
        zero = SolveResult(np.zeros(len(rho)), 0, 0.0, settings.solver, np.zeros(len(rho)))
        return [solved.get(k, zero) for k in range(len(components))]
    out = []
    base = watch.base if watch else None
    for c in components:
        if not np.any(c.patches_lx):
            out.append(SolveResult(np.zeros(len(rho)), 0, 0.0, settings.solver))
            continue
        if watch:
            watch.start(base)
        out.append(
            solve_radiosity(
                arrival,
                rho,
                c.patches_lx,
                area_m2=area_m2,
                solver=settings.solver,
                tolerance=settings.tolerance,
                max_iterations=settings.max_iterations,
                progress=progress,
                on_exitance=watch if watch else None,
            )
        )
        if watch:
            base = base + watch.weight * out[-1].exitance_lm_m2
    if watch:
        watch.start(base)
    return out


def solve_bands(bands, settings, progress=None, watch: _Watcher | None = None) -> list[list[SolveResult]]:
    """One radiosity solve per colour band and source group: ``bands`` is a list of
    (components, arrival, rho (n,), area_m2 (n,)) per band. With a block solver
    (``gmres``, ``jacobi``: ``engine.solve.BLOCK_SOLVERS``) every lit (band, group) column
    on the same arrival operator goes into one block (K applied once per iteration for all
    of them); the other solvers solve each band as ``solve_components``. Returns [band][group] SolveResults."""
    if settings.solver not in BLOCK_SOLVERS:
        out = []
        for band, (c, k, r, a) in enumerate(bands):
            if watch:
                watch.weight = float(Y_WEIGHTS[band])
            out.append(solve_components(c, k, r, a, settings, progress, watch))
        return out
    out = [[SolveResult(np.zeros(len(r)), 0, 0.0, settings.solver) for _ in c] for c, _, r, _ in bands]
    by_operator: dict[int, list[tuple[int, int]]] = {}
    for i, (comps, arrival, _, _) in enumerate(bands):
        for g, comp in enumerate(comps):
            if np.any(comp.patches_lx):
                by_operator.setdefault(id(arrival), []).append((i, g))
    for cols in by_operator.values():
        arrival = bands[cols[0][0]][1]
        rho = np.stack([np.asarray(bands[i][2], dtype=float) for i, _ in cols], axis=1)
        rhs = np.stack([rho[:, k] * bands[i][0][g].patches_lx for k, (i, g) in enumerate(cols)], axis=1)
        solved = BLOCK_SOLVERS[settings.solver](
            arrival, rho, rhs, settings.tolerance, settings.max_iterations
        )
        for (i, g), res in zip(cols, solved, strict=True):
            out[i][g] = res
    return out


def photometric_sensors(bands: list[list[SensorResult]]) -> list[SensorResult]:
    """Each sensor set's CIE Y combination Σ_c w_c X_c of its three band results (every
    quantity is linear in the light; the noise combines as Σ_c w_c σ_c, an upper bound
    of the combination's standard error), with the bands kept in ``band_illuminance_lx``."""
    from .colour import combine

    w = [float(x) for x in Y_WEIGHTS]
    out = []
    for sets in zip(*bands, strict=True):
        first = sets[0]

        def mix(name, sets=sets):
            return combine([getattr(s, name) for s in sets], w)

        out.append(
            SensorResult(
                first.name,
                first.points_m,
                first.normals,
                mix("illuminance_lx"),
                mix("noise_lx"),
                mix("daylight_factor_pct"),
                first.grid,
                mix("sky_component_pct"),
                externally_reflected_component_pct=mix("externally_reflected_component_pct"),
                internally_reflected_component_pct=mix("internally_reflected_component_pct"),
                daylight_lx=mix("daylight_lx"),
                luminaire_groups_lx=mix("luminaire_groups_lx"),
                band_illuminance_lx=np.stack([s.illuminance_lx for s in sets]),
            )
        )
    return out


def simulate_bands(
    scene: Scene,
    *,
    cache: GeometryCache | None = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    limits: ResourceLimits | None = None,
    on_exitance: ExitanceCallback | None = None,
) -> Solution:
    """Solve a coloured scene: once per band r, g, b (engine/colour.py, docs/methods.md
    "Colour") on the same geometry, and report the CIE Y combination of the bands.

    Each band is the grey scene of its ρ_c, τ_c; its direct light is the white sources'
    direct light scaled per source group by the group's band factor k_c. Bands whose
    transmittances agree share one geometry artefact (form factors, gather rays) and
    one direct-light computation through the cache; a tinted pane (τ differing between
    bands) gets the form factors of each band's τ, as rays cross panes with τ."""
    from .colour import BANDS, group_factors, photometric, scale_direct
    from .colour import band_scene as make_band_scene
    from .result import colour_entry, result_document

    report = progress_reporter(progress, cancel)
    settings = scene.settings.resolved()
    t_start = time.perf_counter()
    cache = cache if cache is not None else GeometryCache(max_items=len(BANDS))
    factors = group_factors(scene)
    times: dict = {}
    bands = []
    operators: dict = {}
    reused = True
    for c in range(len(BANDS)):
        sc = make_band_scene(scene, c)
        key = geometry_key(sc, settings)
        art = cache.get(key)
        if art is None:
            reused = False
            art = build_geometry(sc, settings, limits, report)
            cache.put(art)
            times.update(art.build_seconds)
        rho, tau = material_arrays(sc, art.patches)
        report("direct light", c / len(BANDS))
        t = time.perf_counter()
        dkey = direct_key(sc, art.key)
        white = cache.get_extra(dkey)
        if white is None:
            white = direct_light(
                sc,
                settings,
                glazing_tracer(sc, art),
                art.patches,
                tau,
                *stacked_sensors(art.layouts)[:2],
                report,
            )
            cache.put_extra(dkey, white)
        times["direct_s"] = times.get("direct_s", 0.0) + time.perf_counter() - t
        arrival = operators.get(art.key)  # one per geometry: solve_bands groups by it
        if arrival is None:
            arrival = arrival_for(settings.solver, art.form_factors, art.patches.area_m2, cache, art.key)
            operators[art.key] = arrival
        bands.append((sc, art, scale_direct(white, factors, c), rho, tau, arrival))

    report("solve", 0.0)
    t = time.perf_counter()
    watch = _Watcher(on_exitance, scene, bands[0][1].patches, 1.0)
    parts = solve_bands(
        [(d.components, k, r, a.patches.area_m2) for _, a, d, r, _, k in bands], settings, report, watch
    )
    b = [
        sum((p.exitance_lm_m2 for p in ps), np.zeros(a.patches.n_patches))
        for (_, a, *_), ps in zip(bands, parts, strict=True)
    ]
    h = [d.patches_lx + k @ bc for (_, _, d, _, _, k), bc in zip(bands, b, strict=True)]
    times["solve_s"] = time.perf_counter() - t
    flat = [p for ps in parts for p in ps]
    sol = SolveResult(
        photometric(b),
        int(sum(p.iterations for p in flat)),
        float(max((p.residual for p in flat), default=0.0)),
        settings.solver,
    )

    t = time.perf_counter()
    results = photometric_sensors(
        [sensor_results(a, d, ps, bc) for (_, a, d, *_), ps, bc in zip(bands, parts, b, strict=True)]
    )
    times["sensors_s"] = time.perf_counter() - t
    report("energy", 0.0)
    energy = photometric(
        [
            energy_balance(a.patches, a.form_factors, d, r, tau, bc, hc)
            for (_, a, d, r, tau, _), bc, hc in zip(bands, b, h, strict=True)
        ]
    )
    direct = photometric([d for _, _, d, *_ in bands])
    art0 = bands[0][1]
    patches = art0.patches
    times["total_s"] = time.perf_counter() - t_start
    n_sensors = sum(len(lay.points_m) for lay in art0.layouts)
    counts = {
        "patches": patches.n_patches,
        "triangles": len(patches.triangles),
        "form_factor_rays": art0.form_factors.rays,
        "sensor_points": n_sensors,
        "sensor_rays": n_sensors * art0.gather.rays_per_sensor,
        "geometry_reused": reused,
        "colour_bands": len(BANDS),
        "geometries": len({id(a) for _, a, *_ in bands}),
    }
    b_y, h_y = photometric(b), photometric(h)
    doc = result_document(
        scene, settings, patches, results, energy, sol, h_y, b_y, counts, times, direct.daylight
    )
    band_apparent = np.stack(
        [
            (bc + (d.daylight.transmitted_exitance_lm_m2 if d.daylight is not None else 0.0)) / np.pi
            for (_, _, d, *_), bc in zip(bands, b, strict=True)
        ]
    )
    doc["colour"] = colour_entry(patches, b, h)
    solution = Solution(
        scene,
        settings,
        patches,
        b_y,
        h_y,
        direct.patches_lx,
        tuple(results),
        energy,
        sol,
        doc,
        direct,
        band_apparent_luminance_cd_m2=band_apparent,
    )
    one_geometry = all(a is art0 for _, a, *_ in bands)
    glare_art = art0 if one_geometry else dataclasses.replace(art0, through=None)  # panes at Y τ
    solution = with_observers(solution, lambda: glazing_tracer(scene, glare_art), report)
    solution = with_en17037(solution, lambda: glazing_tracer(scene, glare_art))
    report("done", 1.0)
    return solution


DAYLIGHT_FACTOR_SKIES = ("cie_overcast", "uniform")


def sensor_results(art: GeometryArtefact, direct: DirectLight, parts, b) -> list[SensorResult]:
    """Sensor sets: total illuminance, its noise, each source group's part, and under an
    overcast or uniform sky the daylight factor and its split-flux components.

    Definitions (CIE 16-1970 "Daylight"; BS 8206-2 / BRE "Daylight factor"):

    - daylight factor: "the ratio of the illuminance at a point on a given plane due to the
      light received directly or indirectly from a sky of assumed or known luminance
      distribution, to the illuminance on a horizontal plane due to an unobstructed
      hemisphere of this sky; the contribution of direct sunlight to both illuminances is
      excluded." Here: E from the sky and the ground it lights (with every interreflection
      of that light) / E_h of the sky vault; no sun, no electric light; only for the CIE
      overcast and uniform skies, for which the definition is meant.
    - sky component: the part "received directly from the sky" (through openings with τ,
      or unobstructed): the sky vault only, never the ground.
    - externally reflected component: the part received directly from external reflecting
      surfaces: the ground, and surfaces seen through an opening (glazing or hole).
    - internally reflected component: the part received from internal reflecting surfaces
      (surfaces seen not through an opening).
    """
    gather = art.gather
    b_sky = parts[0].exitance_lm_m2 if direct.daylight is not None else None
    indirect, noise = gather.indirect_lx(b)
    e_sensor = direct.sensors_lx + indirect
    per = [
        c.sensors_lx + gather.weights @ p.exitance_lm_m2
        for c, p in zip(direct.components, parts, strict=True)
    ]
    day = direct.daylight
    df = sc = erc = irc = daylight_lx = None
    if day is not None:
        noise = np.hypot(noise, day.sensors.noise_lx)
        daylight_lx = per[0] + per[1]
        if day.sky.kind in DAYLIGHT_FACTOR_SKIES:
            e_h = day.sky.horizontal_illuminance_lx
            via = gather.via_lx(b_sky)
            sc = 100.0 * day.sensors.sky_lx / e_h
            erc = 100.0 * (day.sensors.ground_lx + via) / e_h
            irc = 100.0 * (gather.weights @ b_sky - via) / e_h
            df = 100.0 * per[0] / e_h
    groups = [c for c in direct.components if c.kind == "luminaires"]
    group_lx = [per[k] for k, c in enumerate(direct.components) if c.kind == "luminaires"]
    results = []
    start = 0
    for lay in art.layouts:
        sl = slice(start, start + len(lay.points_m))

        def cut(x, sl=sl):
            return None if x is None else x[sl]

        results.append(
            SensorResult(
                lay.name,
                lay.points_m,
                lay.normals,
                e_sensor[sl],
                noise[sl],
                cut(df),
                lay.grid,
                cut(sc),
                externally_reflected_component_pct=cut(erc),
                internally_reflected_component_pct=cut(irc),
                daylight_lx=cut(daylight_lx),
                luminaire_groups_lx={g.name: e[sl] for g, e in zip(groups, group_lx, strict=True)},
            )
        )
        start = sl.stop
    return results


__all__ = [
    "Component",
    "Daylight",
    "DirectLight",
    "Energy",
    "ExitancePreview",
    "ResourceLimits",
    "SensorResult",
    "Solution",
    "arrival_for",
    "build_geometry",
    "check_form_factor_method",
    "direct_key",
    "direct_light",
    "energy_balance",
    "glazing_tracer",
    "luminaire_groups",
    "material_arrays",
    "photometric_sensors",
    "sensor_results",
    "simulate",
    "simulate_adaptive",
    "simulate_bands",
    "solve_bands",
    "solve_components",
]
