"""The pipeline: Scene -> PatchSet -> FormFactors -> E₀ -> B -> sensors -> result.

``simulate`` strings the pure steps together. The geometry-only steps (patches, form
factors, sensor layouts, gather rays) are fetched from a ``GeometryCache`` when the
geometry and ray settings are unchanged.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .cache import GeometryArtefact, GeometryCache, geometry_key
from .daylight import DaylightDirect, daylight_scene, direct_daylight, opening_inflow_lm, per_opening_lm
from .direct import direct_illuminance_lx, light_sources, source_loss_lm
from .errors import CancelledError, ResourceLimitError
from .formfactors import exact_form_factors, hemisphere_form_factors, patch_quadrature
from .patches import PatchSet, build_patches
from .rays import RayTracer, ray_offset_m
from .scene import ResolvedSettings, Scene
from .sensors import GridLayout, gather_weights, sensor_layouts
from .sky import SkyDistribution, prepare_sky
from .solve import SolveResult, solve_radiosity

Progress = Callable[[str, float], None]

SOURCE_LOSS_RAYS = 1 << 14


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


@dataclass(frozen=True)
class Energy:
    """Flux accounting [lm]; balance_error = (emitted − absorbed − escaped) / emitted."""

    emitted_lm: float
    direct_on_surfaces_lm: float
    absorbed_lm: float
    escaped_lm: float
    absorbed_per_element_lm: dict
    balance_error: float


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


def _reporter(progress: Progress | None, cancel: Callable[[], bool] | None) -> Progress:
    def report(stage: str, fraction: float) -> None:
        if cancel is not None and cancel():
            raise CancelledError(f"cancelled during {stage}")
        if progress is not None:
            progress(stage, fraction)

    return report


def build_geometry(
    scene: Scene,
    settings: ResolvedSettings,
    limits: ResourceLimits | None = None,
    progress: Progress | None = None,
) -> GeometryArtefact:
    """Patches, form factors, sensor layouts and gather weights (geometry only)."""
    report = progress or (lambda stage, fraction: None)
    times = {}
    t = time.perf_counter()
    report("patches", 0.0)
    patches = build_patches(scene, settings.patch_size_m)
    layouts = tuple(sensor_layouts(scene))
    n_sensors = sum(len(lay.points_m) for lay in layouts)
    times["patches_s"] = time.perf_counter() - t
    limits = limits or ResourceLimits()
    if limits.max_patches is not None and patches.n_patches > limits.max_patches:
        raise ResourceLimitError(
            f"the scene needs {patches.n_patches} patches, more than the limit {limits.max_patches}; "
            "raise settings.patch_size_m",
            limit="patches",
            requested=patches.n_patches,
            allowed=limits.max_patches,
        )
    rays = patches.n_patches * settings.rays_per_patch + n_sensors * settings.sensor_rays
    if limits.max_rays is not None and rays > limits.max_rays:
        raise ResourceLimitError(
            f"the scene needs {rays} rays, more than the limit {limits.max_rays}; "
            "lower settings.rays_per_patch or settings.sensor_rays",
            limit="rays",
            requested=rays,
            allowed=limits.max_rays,
        )
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    t = time.perf_counter()
    if settings.form_factors == "exact":
        ff = exact_form_factors(patches, tracer, progress=report)
    else:
        ff = hemisphere_form_factors(patches, tracer, settings.rays_per_patch, settings.seed, progress=report)
    times["form_factors_s"] = time.perf_counter() - t
    t = time.perf_counter()
    report("sensor rays", 0.0)
    pts = np.concatenate([lay.points_m for lay in layouts]) if layouts else np.zeros((0, 3))
    nrm = np.concatenate([lay.normals for lay in layouts]) if layouts else np.zeros((0, 3))
    gather = gather_weights(patches, tracer, pts, nrm, settings.sensor_rays, settings.seed)
    times["sensor_rays_s"] = time.perf_counter() - t
    return GeometryArtefact(geometry_key(scene, settings), patches, ff, layouts, gather, times, tracer)


def material_arrays(scene: Scene, patches: PatchSet) -> tuple[np.ndarray, np.ndarray]:
    """Per-patch reflectance and transmittance [-] from the scene's current materials."""
    rho = np.array([scene.materials[e.material].reflectance for e in patches.elements])
    tau = np.array([scene.materials[e.material].transmittance for e in patches.elements])
    return rho[patches.element], tau[patches.element]


def simulate(
    scene: Scene,
    *,
    cache: GeometryCache | None = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    limits: ResourceLimits | None = None,
) -> Solution:
    """Solve a scene end to end."""
    from .result import result_document

    report = _reporter(progress, cancel)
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
    sensor_pts = np.concatenate([lay.points_m for lay in art.layouts]) if art.layouts else np.zeros((0, 3))
    sensor_nrm = np.concatenate([lay.normals for lay in art.layouts]) if art.layouts else np.zeros((0, 3))

    report("direct light", 0.0)
    t = time.perf_counter()
    dkey = direct_key(scene, art.key)
    direct = cache.get_extra(dkey) if cache is not None else None
    if direct is None:
        direct = direct_light(scene, settings, art.ray_tracer(), patches, tau, sensor_pts, sensor_nrm, report)
        if cache is not None:
            cache.put_extra(dkey, direct)
    e0, e0_sensors, day = direct.patches_lx, direct.sensors_lx, direct.daylight
    times["direct_s"] = time.perf_counter() - t

    report("solve", 0.0)
    t = time.perf_counter()
    akey = "arrival:" + art.key
    arrival = cache.get_extra(akey) if cache is not None else None
    if arrival is None:
        arrival = ff.arrival_operator(patches.area_m2)
        if cache is not None:
            cache.put_extra(akey, arrival)
    sol = solve_radiosity(
        arrival,
        rho,
        e0,
        area_m2=patches.area_m2,
        solver=settings.solver,
        tolerance=settings.tolerance,
        max_iterations=settings.max_iterations,
    )
    b = sol.exitance_lm_m2
    h = e0 + arrival @ b
    times["solve_s"] = time.perf_counter() - t

    t = time.perf_counter()
    indirect, noise = art.gather.indirect_lx(b)
    e_sensor = e0_sensors + indirect
    df = sc = None
    if day is not None:
        noise = np.hypot(noise, day.sensors.noise_lx)
        e_h = day.sky.horizontal_illuminance_lx
        df = 100.0 * e_sensor / e_h
        sc = 100.0 * day.sensors.sky_lx / e_h
    results = []
    start = 0
    for lay in art.layouts:
        sl = slice(start, start + len(lay.points_m))
        results.append(
            SensorResult(
                lay.name,
                lay.points_m,
                lay.normals,
                e_sensor[sl],
                noise[sl],
                None if df is None else df[sl],
                lay.grid,
                None if sc is None else sc[sl],
            )
        )
        start = sl.stop
    times["sensors_s"] = time.perf_counter() - t

    report("energy", 0.0)
    energy = energy_balance(patches, ff, direct, rho, tau, b, h)
    times["total_s"] = time.perf_counter() - t_start
    report("done", 1.0)
    counts = {
        "patches": patches.n_patches,
        "triangles": len(patches.triangles),
        "form_factor_rays": ff.rays,
        "sensor_points": len(sensor_pts),
        "sensor_rays": len(sensor_pts) * art.gather.rays_per_sensor,
        "geometry_reused": reused,
    }
    doc = result_document(scene, settings, patches, results, energy, sol, h, b, counts, times, day)
    return Solution(scene, settings, patches, b, h, e0, tuple(results), energy, sol, doc, direct)


OPEN_SKY_RAYS_PER_PATCH = 128


@dataclass(frozen=True)
class DirectLight:
    """Light straight from the sources, which depends on geometry, luminaires, sky and
    glazing but not on reflectances (so material variants reuse it).

    patches_lx (n,), sensors_lx (k,): E₀ [lx]; daylight: the Daylight part or None;
    luminaire_flux_lm; luminaire_escaped_lm / luminaire_backface_lm: direct luminaire flux
    leaving the scene / falling on black back faces (independent ray estimates) [lm]
    """

    patches_lx: np.ndarray
    sensors_lx: np.ndarray
    daylight: Daylight | None
    luminaire_flux_lm: float
    luminaire_escaped_lm: float
    luminaire_backface_lm: float


def direct_key(scene: Scene, geometry: str) -> str:
    """What direct light depends on beyond the geometry: sources, sky, glazing."""
    doc = {
        "geometry": geometry,
        "luminaires": [x.model_dump(mode="json") for x in scene.luminaires],
        "files": {k: v.model_dump(mode="json") for k, v in scene.photometric_files.items()},
        "sky": scene.sky.model_dump(mode="json") if scene.sky is not None else None,
        "north_deg": scene.north_deg,
        "glazing": {k: [m.transmittance, m.transmission_model] for k, m in scene.materials.items()},
    }
    return "direct:" + hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def direct_light(scene, settings, tracer, patches, tau, sensor_pts, sensor_nrm, report) -> DirectLight:
    """E₀ [lx] from luminaires and daylight on every patch (quadrature mean) and sensor."""
    offset = ray_offset_m(patches.diagonal_m)
    sources = light_sources(scene, _photometric_sources())
    qp, qw, qo = patch_quadrature(patches)
    e_q = direct_illuminance_lx(sources, qp, patches.normal[qo], tracer, offset).sum(axis=0)
    e0 = np.bincount(qo, weights=qw * e_q, minlength=patches.n_patches)
    e0_sensors = direct_illuminance_lx(sources, sensor_pts, sensor_nrm, tracer, offset).sum(axis=0)
    losses = [
        source_loss_lm(s, patches, tracer, SOURCE_LOSS_RAYS, settings.seed + k) for k, s in enumerate(sources)
    ]
    day = None
    if scene.sky is not None:
        report("daylight", 0.0)
        day = daylight_step(scene, settings, tracer, patches, tau, (qp, qw, qo), sensor_pts, sensor_nrm)
        e0 = e0 + day.patches_lx
        e0_sensors = e0_sensors + day.sensors.total_lx
    return DirectLight(
        e0,
        e0_sensors,
        day,
        float(sum(s.flux_lm for s in sources)),
        float(sum(x[0] for x in losses)),
        float(sum(x[1] for x in losses)),
    )


@dataclass(frozen=True)
class Daylight:
    """Daylight of one run: the prepared sky, direct daylight on patches and sensors.

    patches_lx (n,): direct daylight on each patch (quadrature mean) [lx];
    patches_not_via_lx (n,): the part that did not come through an opening [lx];
    sensors: DaylightDirect at the sensor points; entering_lm: flux through each opening;
    transmitted_exitance_lm_m2 (n,): daylight let in per unit area of each glazed patch
    """

    sky: SkyDistribution
    patches_lx: np.ndarray
    patches_not_via_lx: np.ndarray
    sensors: DaylightDirect
    entering_lm: dict
    transmitted_exitance_lm_m2: np.ndarray


NEAR_OPENING_PATCHES = 3.0  # patch sizes from an opening within which daylight uses quadrature


def near_opening_quadrature(ds, patches: PatchSet, quadrature, patch_size_m: float):
    """Quadrature points for patches near an opening, where daylight varies fast across a
    patch; the centroid (weight 1) for the others, where the midpoint rule's error,
    O((patch size / distance)²), is small. Returns (points (q, 3), weights (q,), patch (q,)).
    """
    qp, qw, qo = quadrature
    if ds.n_cells == 0:
        return patches.centroid_m, np.ones(patches.n_patches), np.arange(patches.n_patches)
    reach = NEAR_OPENING_PATCHES * max(patch_size_m, float(np.sqrt(ds.cell_area_m2.max())))
    near = np.zeros(patches.n_patches, dtype=bool)
    for a in range(0, patches.n_patches, 4096):
        c = patches.centroid_m[a : a + 4096]
        d2 = ((c[:, None, :] - ds.cell_centroid_m[None, :, :]) ** 2).sum(axis=2)
        near[a : a + 4096] = d2.min(axis=1) < reach * reach
    far = np.flatnonzero(~near)
    keep = near[qo]
    return (
        np.concatenate([qp[keep], patches.centroid_m[far]]),
        np.concatenate([qw[keep], np.ones(len(far))]),
        np.concatenate([qo[keep], far]),
    )


def daylight_step(scene, settings, tracer, patches, tau, quadrature, sensor_pts, sensor_nrm) -> Daylight:
    """Direct daylight [lx] on patches and sensors, and the flux entering each opening [lm]."""
    sky = prepare_sky(scene.sky, scene.north_deg)
    ds = daylight_scene(scene, patches, tau, settings.patch_size_m, tracer)
    qp, qw, qo = near_opening_quadrature(ds, patches, quadrature, settings.patch_size_m)
    on_patches = direct_daylight(
        ds,
        sky,
        qp,
        patches.normal[qo],
        OPEN_SKY_RAYS_PER_PATCH,
        settings.seed,
        open_points_m=patches.centroid_m,
        open_normals=patches.normal,
        open_index=qo,
    )
    n = patches.n_patches
    total = np.bincount(qo, weights=qw * on_patches.total_lx, minlength=n)
    not_via = np.bincount(qo, weights=qw * on_patches.not_via_openings_lx, minlength=n)
    on_sensors = direct_daylight(ds, sky, sensor_pts, sensor_nrm, settings.sensor_rays, settings.seed + 1)
    cell_flux = opening_inflow_lm(ds, sky, settings.seed + 2)
    # glazing seen from inside looks as bright as the light it lets in: its diffuse
    # equivalent exitance, for pictures
    transmitted = np.zeros(n)
    glazed = np.flatnonzero(ds.patch_cell >= 0)
    cells = ds.patch_cell[glazed]
    transmitted[glazed] = cell_flux[cells] / ds.cell_area_m2[cells]
    return Daylight(sky, total, not_via, on_sensors, per_opening_lm(ds, cell_flux), transmitted)


def _photometric_sources():
    """The photometric-file source builder, where that module is present."""
    try:
        from .luminaires import photometric_sources
    except ImportError:
        return None
    return photometric_sources


def energy_balance(patches, ff, direct: DirectLight, rho, tau, b, h) -> Energy:
    """Where the light went [lm] (see ``Energy``).

    Light in: luminaire flux, daylight entering through openings (measured at the
    openings) and daylight falling on surfaces by other paths (open sky, sun not through
    an opening). Light out: absorbed by surfaces and black back faces, or escaped
    (directly from luminaires, reflected out of the scene, transmitted out by glazing).

    rho, tau : (n,) reflectance, transmittance [-]; b : (n,) exitance [lm/m²];
    h : (n,) irradiance [lx]
    """
    day = direct.daylight
    e0 = direct.patches_lx
    direct_escaped, direct_back = direct.luminaire_escaped_lm, direct.luminaire_backface_lm
    a = patches.area_m2
    emitted = direct.luminaire_flux_lm
    if day is not None:
        emitted += sum(day.entering_lm.values()) + float((a * day.patches_not_via_lx).sum())
    leaving = a * b
    per_patch_absorbed = a * (1 - rho - tau) * h + leaving * ff.backface_fraction
    absorbed = float(per_patch_absorbed.sum()) + direct_back
    escaped = float(direct_escaped + (leaving * ff.escape_fraction).sum() + (a * tau * h).sum())
    per_element = np.bincount(patches.element, weights=per_patch_absorbed, minlength=len(patches.elements))
    balance = (emitted - absorbed - escaped) / emitted if emitted > 0 else 0.0
    return Energy(
        emitted_lm=emitted,
        direct_on_surfaces_lm=float((a * e0).sum()),
        absorbed_lm=absorbed,
        escaped_lm=escaped,
        absorbed_per_element_lm={
            e.name: float(v) for e, v in zip(patches.elements, per_element, strict=True)
        },
        balance_error=float(balance),
    )
