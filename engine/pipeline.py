"""The pipeline: Scene -> PatchSet -> FormFactors -> E₀ -> B -> sensors -> result.

``simulate`` strings the pure steps together. The geometry-only steps (patches, form
factors, sensor layouts, gather rays) are fetched from a ``GeometryCache`` when the
geometry and ray settings are unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .cache import GeometryArtefact, GeometryCache, geometry_key
from .direct import direct_illuminance_lx, light_sources, source_loss_lm
from .errors import CancelledError, ResourceLimitError
from .formfactors import exact_form_factors, hemisphere_form_factors, patch_quadrature
from .patches import PatchSet, build_patches
from .rays import RayTracer, ray_offset_m
from .scene import ResolvedSettings, Scene
from .sensors import GridLayout, gather_weights, sensor_layouts
from .solve import SolveResult, solve_radiosity

Progress = Callable[[str, float], None]

SOURCE_LOSS_RAYS = 1 << 16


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

    @property
    def luminance_cd_m2(self) -> np.ndarray:
        """Patch luminance L = B / π [cd/m²]."""
        return self.exitance_lm_m2 / np.pi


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
    return GeometryArtefact(geometry_key(scene, settings), patches, ff, layouts, gather, times)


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
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    offset = ray_offset_m(patches.diagonal_m)
    rho, tau = material_arrays(scene, patches)

    report("direct light", 0.0)
    t = time.perf_counter()
    sources = light_sources(scene, _photometric_sources())
    qp, qw, qo = patch_quadrature(patches)
    e_q = direct_illuminance_lx(sources, qp, patches.normal[qo], tracer, offset).sum(axis=0)
    e0 = np.bincount(qo, weights=qw * e_q, minlength=patches.n_patches)
    sensor_pts = np.concatenate([lay.points_m for lay in art.layouts]) if art.layouts else np.zeros((0, 3))
    sensor_nrm = np.concatenate([lay.normals for lay in art.layouts]) if art.layouts else np.zeros((0, 3))
    e0_sensors = direct_illuminance_lx(sources, sensor_pts, sensor_nrm, tracer, offset).sum(axis=0)
    times["direct_s"] = time.perf_counter() - t

    report("solve", 0.0)
    t = time.perf_counter()
    arrival = ff.arrival_operator(patches.area_m2)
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
    results = []
    start = 0
    for lay in art.layouts:
        k = len(lay.points_m)
        sl = slice(start, start + k)
        results.append(
            SensorResult(lay.name, lay.points_m, lay.normals, e_sensor[sl], noise[sl], None, lay.grid)
        )
        start += k
    times["sensors_s"] = time.perf_counter() - t

    report("energy", 0.0)
    energy = energy_balance(patches, ff, sources, tracer, rho, tau, e0, b, h, settings.seed)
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
    doc = result_document(scene, settings, patches, results, energy, sol, h, b, counts, times)
    return Solution(scene, settings, patches, b, h, e0, tuple(results), energy, sol, doc)


def _photometric_sources():
    """The photometric-file source builder, where that module is present."""
    try:
        from .luminaires import photometric_sources
    except ImportError:
        return None
    return photometric_sources


def energy_balance(patches, ff, sources, tracer, rho, tau, e0, b, h, seed) -> Energy:
    """Where the luminaires' flux went [lm] (see ``Energy``)."""
    a = patches.area_m2
    emitted = float(sum(s.flux_lm for s in sources))
    losses = [source_loss_lm(s, patches, tracer, SOURCE_LOSS_RAYS, seed + k) for k, s in enumerate(sources)]
    direct_escaped = sum(x[0] for x in losses)
    direct_back = sum(x[1] for x in losses)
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
