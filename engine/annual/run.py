"""The annual run: a scene and a weather year -> hourly illuminance at every sensor ->
annual metrics (docs/annual.md, "The annual run").

Orchestration only; each step lives in its module:

1. ``sky patches``: the sun of every record (``weather.sun_positions``), each record's
   Perez sky as patch luminances (``perez_vector.perez_sky_vectors``, Reinhart MF
   ``annual.sky_subdivision``) and the room's daylight coefficients per window group
   (``coefficients.daylight_coefficients``: sensors × sky patches, by radiosity).
2. ``sun``: the sun at its true position every sunlit record, per window group, direct
   and interreflected (``sun.hourly_sun_light``), never smeared over patches.
3. ``hourly products``: E_g = S C_gᵀ + D_g per window group (``hourly``), the LM-83
   shade schedule from the shades-open direct sun (``shading``), and the illuminance
   with the shades operated; in chunks of sensors (``split``: the schedule from counts
   summed over the chunks), so the per-group arrays exist for one chunk at a time, and
   the chunks can run as separate tasks (service.executors.dask).
4. ``metrics``: per sensor and per sensor set (``metrics``): DA and cDA at each
   threshold, UDI bins, sDA (shades operated), ASE (direct sun, shades open), EN 17037
   daylight provision (shades operated, the 4380 daylight hours), LEED v4.1 option 1.

Window groups are the shade groups of the annual block; the openings in no group form
the last group "" (contract of ``coefficients`` and ``sun``), which has no shade. A shade
group closed passes ``closed_fraction`` of its open state, or, with ``closed_material``,
the light of a second run of coefficients and sun in which that group's openings are
made of the closed material (the other panes keep their own material in the open
state's run; the closed run changes only the light *through* the closed group, so the
change of the closed panes' own reflectance seen from inside by the light of other groups
is not counted).

Records whose sky vector is zero and that have no sun (night) give zero illuminance and
are not multiplied out.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cache import GeometryCache
from ..errors import SceneError
from ..glare.annual import AnnualGlare, annual_glare, observer_sensor_name, with_observer_sensors
from ..pipeline import progress_reporter
from ..scene import Annual, Scene
from ..sensors import sensor_layouts, sensor_point_areas_m2
from .coefficients import daylight_coefficients
from .metrics.da import continuous_daylight_autonomy_pct, daylight_autonomy_pct
from .metrics.en17037 import daylight_hours_centred_on_noon, daylight_provision
from .metrics.leed import leed_v41_daylight_option1
from .metrics.lm83 import annual_sunlight_exposure, spatial_daylight_autonomy
from .metrics.udi import useful_daylight_illuminance
from .perez_vector import perez_sky_vectors
from .schedule import Occupancy, occupancy_between, occupancy_from_mask, occupancy_hours
from .shading import ShadeSchedule
from .split import (
    SENSOR_CHUNK,
    AnnualLight,
    light_of,
    lit_records,
    lit_schedule,
    operated_all,
    place_chunks,
    sensor_chunks,
)
from .sun import hourly_sun_light
from .weather import Weather, standard_utc_offset_h, sun_positions

Progress = Callable[[str, float], None]

ANNUAL_STAGES = ("sky patches", "sun", "hourly products", "metrics")
GEOMETRY_STAGES = ("patches", "form factors", "sensor rays")
"""Stages the coefficient step reports under their own names (the geometry it builds);
everything else it and the sun step report is shown as their annual stage."""


@dataclass(frozen=True, eq=False)
class SetMetrics:
    """Annual metrics of one sensor set. Per-sensor arrays are (n,), in the set's order.

    da_pct, cda_pct: {threshold [lx]: (n,) [%]}; udi_pct: {bin: (n,) [%]} with bins
    'fell_short' (< 100 lx), 'supplementary' (100–300), 'autonomous' (300–3000),
    'exceeded' (> 3000), 'combined' (100–3000)
    sda: LM-83 sDA (shades operated); ase: LM-83 ASE (direct sun, shades open)
    en17037: EN 17037 daylight provision (per-hour aggregation), or None
    areas_m2: (n,) area each point stands for [m²], or None (equal weights)
    """

    da_pct: dict[float, np.ndarray]
    cda_pct: dict[float, np.ndarray]
    udi_pct: dict[str, np.ndarray]
    sda: object
    ase: object
    en17037: object | None
    areas_m2: np.ndarray | None


@dataclass(frozen=True, eq=False)
class AnnualSensorSet:
    """One sensor set's annual answer.

    name; layout: engine.sensors.SensorLayout (points, normals, grid for maps)
    illuminance_lx: (h_occ, n) daylight with shades operated in the occupied records [lx]
    direct_sun_lx: (h_occ, n) direct sun with every shade open in those records [lx]
    median_lx: (h,) the set's median illuminance, shades operated, every record [lx]
    metrics: SetMetrics
    """

    name: str
    layout: object
    illuminance_lx: np.ndarray
    direct_sun_lx: np.ndarray
    median_lx: np.ndarray
    metrics: SetMetrics


@dataclass(frozen=True, eq=False)
class AnnualResult:
    """An annual run.

    weather: the Weather (its identity and site); occupancy: the occupied records
    groups: window-group names (the shade groups, then "" for openings in none)
    schedule: the LM-83 shade schedule over the shade groups, (h, g) per record, or None
    sets: one AnnualSensorSet per sensor set, in scene order
    leed: LEED v4.1 option 1 over the regularly occupied spaces, or None (with the reason
    in leed_note); daylight_hours: (h,) bool, EN 17037's daylight hours
    patches: sky patches of the subdivision (without the ground); timings_s: per stage
    """

    scene: Scene
    annual: Annual
    weather: Weather
    occupancy: Occupancy
    groups: tuple[str, ...]
    schedule: ShadeSchedule | None
    sets: tuple[AnnualSensorSet, ...]
    leed: object | None
    leed_note: str | None
    daylight_hours: np.ndarray
    patches: int
    sun_hours: int
    dark_with_diffuse: int
    timings_s: dict[str, float] = field(default_factory=dict)
    glare: AnnualGlare | None = None
    document: dict = field(default_factory=dict, repr=False)


def _as_stage(report: Progress, stage: str) -> Progress:
    """A sub-step's progress shown as ``stage`` (geometry stages keep their names)."""

    def sub(name: str, fraction: float) -> None:
        report(name if name in GEOMETRY_STAGES else stage, fraction)

    return sub


def occupancy_of(annual: Annual, weather: Weather) -> Occupancy:
    """The occupied records of the annual block's schedule (engine.annual.schedule)."""
    occ = annual.occupancy
    if occ.mask is not None:
        return occupancy_from_mask(weather, occ.mask)
    if occ.hours is not None:
        return occupancy_hours(weather, occ.hours, occ.clock, annual.time_zone)
    return occupancy_between(weather, occ.start_hour, occ.end_hour, occ.clock, annual.time_zone)


def check_time_zone(annual: Annual, weather: Weather) -> None:
    """SceneError at annual.time_zone when the zone's standard time is not the weather's clock."""
    if annual.time_zone is None:
        return
    year = int(weather.hour_end_utc[0].astype("datetime64[Y]").astype(int) + 1970)
    std = standard_utc_offset_h(annual.time_zone, year)
    if abs(std - weather.site.utc_offset_h) > 1e-9:
        raise SceneError(
            ("annual", "time_zone"),
            f"{annual.time_zone} keeps standard time UTC{std:+g} h but the weather's clock is "
            f"UTC{weather.site.utc_offset_h:+g} h",
        )


def load_weather(
    annual: Annual, base_dir: str | Path | None = None, library: str | Path | None = None
) -> Weather:
    """The annual block's weather: ``weather`` (a file name: relative to ``base_dir``, the
    scene file's folder, or a file of ``library``, the service's weather folder, where only
    plain names are accepted) or ``weather_inline`` (a file's text, or hourly arrays).

    Raises SceneError at annual.weather when there is none or the file is missing, and
    engine.annual.weather.WeatherError (line and field) when it is malformed."""
    import tempfile

    from .weather import read_weather, weather_from_arrays

    if annual.weather is not None:
        name = annual.weather
        if library is not None:
            if Path(name).name != name or name.startswith("."):
                raise SceneError(("annual", "weather"), f"{name!r} is not a plain file name")
            path = Path(library) / name
        else:
            path = Path(base_dir or ".") / name
        if not path.is_file():
            where = "in the service's weather library" if library is not None else f"at {path}"
            raise SceneError(("annual", "weather"), f"no weather file {name!r} {where}")
        return read_weather(path)
    inline = annual.weather_inline
    if inline is None:
        raise SceneError(("annual", "weather"), "no weather: name a weather file or give weather_inline")
    if inline.file is not None:
        safe = Path(inline.file.name).name or "inline.epw"
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / safe
            path.write_text(inline.file.text, encoding="utf-8")
            return read_weather(path)
    a = inline.arrays
    return weather_from_arrays(
        [x.isoformat() for x in a.hour_end],
        latitude_deg=a.latitude_deg,
        longitude_deg=a.longitude_deg,
        elevation_m=a.elevation_m,
        utc_offset_h=a.utc_offset_h,
        time_zone=annual.time_zone,
        direct_normal_irradiance_w_m2=a.direct_normal_irradiance_w_m2,
        diffuse_horizontal_irradiance_w_m2=a.diffuse_horizontal_irradiance_w_m2,
        direct_normal_illuminance_lx=a.direct_normal_illuminance_lx,
        diffuse_horizontal_illuminance_lx=a.diffuse_horizontal_illuminance_lx,
        dew_point_c=a.dew_point_c,
        name=a.name,
    )


def with_eyes(scene: Scene) -> Scene:
    """The scene with an eye sensor set per observer (engine.glare.annual), so the run
    gives each observer's vertical eye illuminance every hour; unchanged when it has no
    observers or already carries their eye sets."""
    have = {s.name for s in scene.sensors}
    if all(observer_sensor_name(o.name) in have for o in scene.observers):
        return scene
    return with_observer_sensors(scene)


def eye_glare(scene: Scene, sets) -> AnnualGlare | None:
    """Annual glare (engine.glare.annual.annual_glare: DGPs, glare autonomy, EN 17037
    glare protection) from the observers' eye sets over the occupied records, shades as
    operated; None without observers. The full DGP of sun-in-view hours is not computed
    here: those hours carry DGPs (docs/glare.md)."""
    if not scene.observers:
        return None
    by_name = {s.name: s for s in sets}
    eyes = [by_name[observer_sensor_name(o.name)] for o in scene.observers]
    ev = np.column_stack([e.illuminance_lx[:, 0] for e in eyes])
    occupied = np.ones(ev.shape[0], dtype=bool)  # the rows are the occupied records
    return annual_glare(ev, occupied, observers=[o.name for o in scene.observers])


def window_groups(annual: Annual) -> dict[str, list[str]] | None:
    """{shade group name: opening names}, or None with no shade groups."""
    return {g.name: list(g.openings) for g in annual.shade_groups} or None


def closed_scene(scene: Scene, annual: Annual) -> Scene | None:
    """The scene with every ``closed_material`` group's openings made of that material, or
    None when no group has one."""
    swap = {o: g.closed_material for g in annual.shade_groups if g.closed_material for o in g.openings}
    if not swap:
        return None
    doc = scene.model_dump(mode="python")
    for s in doc["surfaces"]:
        for a in s["apertures"]:
            if a["name"] in swap:
                a["material"] = swap[a["name"]]
    return Scene.model_validate(doc)


def _metrics(scene_annual: Annual, occupied, direct_occupied, daylight, areas) -> SetMetrics:
    m = scene_annual.metrics
    da = {t: daylight_autonomy_pct(occupied, t) for t in m.da_thresholds_lx}
    cda = {t: continuous_daylight_autonomy_pct(occupied, t) for t in m.da_thresholds_lx}
    u = useful_daylight_illuminance(occupied)
    udi = {
        "fell_short": u.fell_short_pct,
        "supplementary": u.supplementary_pct,
        "autonomous": u.autonomous_pct,
        "exceeded": u.exceeded_pct,
        "combined": u.combined_pct,
    }
    sda = spatial_daylight_autonomy(occupied, areas, m.sda_threshold_lx, m.sda_time_fraction)
    ase = annual_sunlight_exposure(direct_occupied, areas, m.ase_threshold_lx, m.ase_hours)
    en = daylight_provision(daylight, areas, m.en17037_opening) if m.en17037 else None
    return SetMetrics(da, cda, udi, sda, ase, en, areas)


def _leed(annual: Annual, scene: Scene, sets) -> tuple[object | None, str | None]:
    names = annual.metrics.leed_spaces
    if names is None:
        names = [s.name for s in scene.sensors if s.type == "grid"]
    if not names:
        return None, "no regularly occupied space: no grid sensor set and no metrics.leed_spaces"
    by_name = {s.name: s for s in sets}
    chosen = [by_name[n] for n in names]
    missing = [s.name for s in chosen if s.metrics.areas_m2 is None]
    if missing:
        return None, f"sensor sets without point areas (areas_m2): {', '.join(missing)}"
    result = leed_v41_daylight_option1(
        [s.metrics.sda.percent for s in chosen],
        [float(s.metrics.areas_m2.sum()) for s in chosen],
        [s.metrics.ase.percent for s in chosen],
    )
    return result, None


def simulate_annual(
    scene: Scene,
    weather: Weather,
    *,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    cache_dir: str | Path | None = None,
    cache=None,
    sensor_chunk: int = SENSOR_CHUNK,
) -> AnnualResult:
    """The annual run of a scene under a weather year (module docstring).

    scene: with an ``annual`` block (SceneError at ``annual`` without one); weather: the
    year (engine.annual.weather); progress(stage, fraction) hears the stages of
    ``ANNUAL_STAGES`` (and the geometry stages); cancel() -> True stops the run with
    CancelledError; cache_dir: where coefficients and sun light are cached; cache: an
    engine.cache.GeometryCache the steps share (default: one over cache_dir);
    sensor_chunk: sensors per chunk of steps 3 and 4 (engine.annual.split).
    """
    if cache_dir is None and cache is None:  # the steps share the geometry through a folder
        with tempfile.TemporaryDirectory(prefix="heliodon-annual-") as tmp:
            return simulate_annual(
                scene, weather, progress=progress, cancel=cancel, cache_dir=tmp, sensor_chunk=sensor_chunk
            )
    report = progress_reporter(progress, cancel)
    scene = with_eyes(check_annual(scene))
    cache = cache if cache is not None else GeometryCache(cache_dir)
    light = annual_light(scene, weather, progress=report, cancel=cancel, cache_dir=cache_dir, cache=cache)
    return annual_result_of(
        scene, weather, light, progress=report, sensor_chunk=sensor_chunk, geometry_cache=cache
    )


def check_annual(scene: Scene) -> Scene:
    """The scene, or SceneError when it has no annual block or no sensor set."""
    if scene.annual is None:
        raise SceneError(("annual",), "the scene has no annual block")
    if not scene.sensors:
        raise SceneError(("sensors",), "an annual run needs at least one sensor set")
    return scene


def annual_light(
    scene: Scene,
    weather: Weather,
    *,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    cache_dir: str | Path | None = None,
    cache=None,
) -> AnnualLight:
    """Steps 1 and 2 (module docstring) of a scene that already carries its observers'
    eye sets (``with_eyes``): the sky vectors, the daylight coefficients and the sun light
    of every sensor, for the open and the closed-material scene; both steps cached under
    ``cache_dir`` (and ``cache``), so a second call for the same scene reads them."""
    annual = check_annual(scene).annual
    report = progress or (lambda stage, fraction: None)
    times: dict[str, float] = {}
    t = time.perf_counter()
    check_time_zone(annual, weather)
    occupancy_of(annual, weather)  # a bad schedule fails before any computation
    groups_in = window_groups(annual)

    cache = cache if cache is not None else GeometryCache(cache_dir)
    cache_dir = cache_dir if cache_dir is not None else getattr(cache, "directory", None)

    report("sky patches", 0.0)
    sun = sun_positions(weather)
    sky = perez_sky_vectors(
        weather,
        sun,
        ground_reflectance=annual.ground_reflectance,
        north_deg=scene.north_deg,
        subdivision=annual.sky_subdivision,
    )
    opts = {"window_groups": groups_in, "cancel": cancel, "cache_dir": cache_dir, "cache": cache}
    dc = daylight_coefficients(
        scene,
        subdivision=annual.sky_subdivision,
        with_exitance=bool(scene.observers),  # glare4: patch exitances for the full DGP
        progress=_as_stage(report, "sky patches"),
        **opts,
    )
    shut = closed_scene(scene, annual)
    dc_closed = None
    if shut is not None:
        dc_closed = daylight_coefficients(
            shut, subdivision=annual.sky_subdivision, progress=_as_stage(report, "sky patches"), **opts
        )
    report("sky patches", 1.0)
    times["sky_patches_s"] = time.perf_counter() - t

    t = time.perf_counter()
    report("sun", 0.0)
    sun_opts = opts | {"latitude_deg": weather.site.latitude_deg}
    sun_light = hourly_sun_light(
        scene, sun, sky.direct_normal_lx, progress=_as_stage(report, "sun"), **sun_opts
    )
    sun_closed = None
    if shut is not None:
        sun_closed = hourly_sun_light(
            shut,
            sun,
            sky.direct_normal_lx,
            hours=sun_light.hours,
            progress=_as_stage(report, "sun"),
            **sun_opts,
        )
    report("sun", 1.0)
    times["sun_s"] = time.perf_counter() - t
    return light_of(annual, sun, sky, dc, sun_light, dc_closed, sun_closed, times)


def annual_result(
    scene: Scene,
    weather: Weather,
    sun,
    sky,
    dc,
    sun_light,
    *,
    dc_closed=None,
    sun_closed=None,
    progress: Progress | None = None,
    timings_s: dict[str, float] | None = None,
    geometry_cache=None,
) -> AnnualResult:
    """Steps 3 and 4 (module docstring) from the light of steps 1 and 2: ``sun``
    (weather.HourlySun), ``sky`` (perez_vector.SkyVectors: luminance_cd_m2 (h, p + 1)),
    ``dc`` (coefficients.DaylightCoefficients), ``sun_light`` (sun.SunLight), and for
    ``closed_material`` shade groups the same two of the closed scene; geometry_cache: an
    engine.cache.GeometryCache with the scene's geometry (the full DGP and the en17037
    section read it; built when it holds none)."""
    light = light_of(scene.annual, sun, sky, dc, sun_light, dc_closed, sun_closed, timings_s)
    return annual_result_of(scene, weather, light, progress=progress, geometry_cache=geometry_cache)


def annual_result_of(
    scene: Scene,
    weather: Weather,
    light: AnnualLight,
    *,
    progress: Progress | None = None,
    sensor_chunk: int = SENSOR_CHUNK,
    geometry_cache=None,
) -> AnnualResult:
    """Steps 3 and 4 from ``light`` in one process, chunk by chunk of ``sensor_chunk``
    sensors (engine.annual.split): the per-group hourly arrays exist for one chunk at a
    time; the result does not depend on the chunk size."""
    report = progress or (lambda stage, fraction: None)
    t = time.perf_counter()
    report("hourly products", 0.0)
    rows = lit_records(light)
    chunks = sensor_chunks(light.n_sensors, sensor_chunk)
    schedule = lit_schedule(light, rows, chunks)
    report("hourly products", 0.1)
    operated, direct_open = operated_all(
        light, rows, schedule, chunks, report=lambda f: report("hourly products", 0.1 + 0.9 * f)
    )
    times = dict(light.timings_s)
    times["hourly_products_s"] = time.perf_counter() - t
    return annual_metrics(
        scene,
        weather,
        light,
        rows,
        schedule,
        operated,
        direct_open,
        progress=report,
        timings_s=times,
        geometry_cache=geometry_cache,
    )


def annual_result_from_chunks(
    scene: Scene,
    weather: Weather,
    light: AnnualLight,
    lit_schedule: ShadeSchedule | None,
    parts,
    *,
    progress: Progress | None = None,
    geometry_cache=None,
) -> AnnualResult:
    """Step 4 from chunks computed elsewhere (service.executors.dask): ``light``
    (``annual_light``), the LM-83 schedule over the lit records (split.schedule_from_counts
    of every chunk's counts, None without shade groups) and ``parts``, (cols, operated
    (L, nc), direct (L, nc)) of split.operated_chunk for chunks covering every sensor once.
    The same numbers as ``simulate_annual`` in one process for the same chunks."""
    scene = with_eyes(check_annual(scene))
    rows = lit_records(light)
    operated, direct_open = place_chunks(parts, len(rows), light.n_sensors)
    return annual_metrics(
        scene,
        weather,
        light,
        rows,
        lit_schedule,
        operated,
        direct_open,
        progress=progress,
        timings_s=light.timings_s,
        geometry_cache=geometry_cache,
    )


def annual_metrics(
    scene: Scene,
    weather: Weather,
    light: AnnualLight,
    rows: np.ndarray,
    lit_schedule: ShadeSchedule | None,
    operated: np.ndarray,
    direct_open: np.ndarray,
    *,
    progress: Progress | None = None,
    timings_s: dict[str, float] | None = None,
    geometry_cache=None,
) -> AnnualResult:
    """Step 4 (module docstring): the metrics and the result from every sensor's lit
    records ``rows`` (L,): ``operated`` (L, n) illuminance with the shades operated by
    ``lit_schedule`` (over the lit records; None without shade groups) and
    ``direct_open`` (L, n) direct sun with every shade open [lx]."""
    annual = scene.annual
    report = progress or (lambda stage, fraction: None)
    times = dict(timings_s or {})
    t0 = time.perf_counter() - sum(times.values())
    occupancy = occupancy_of(annual, weather)
    h = weather.n_hours
    sun, sky, dc = light.sun, light.sky, light.dc
    schedule = None
    if lit_schedule is not None:
        closed = np.zeros((h, light.n_shaded), dtype=bool)
        unresolved = np.zeros(h, dtype=bool)
        closed[rows] = lit_schedule.closed
        unresolved[rows] = lit_schedule.unresolved
        schedule = ShadeSchedule(closed, unresolved, lit_schedule.closed_fraction)
    report("hourly products", 1.0)

    t = time.perf_counter()
    report("metrics", 0.0)
    daylight = daylight_hours_centred_on_noon(sun.altitude_deg) if h % 24 == 0 else np.ones(h, bool)
    where = np.full(h, -1)
    where[rows] = np.arange(len(rows))

    def year_rows(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(mask.sum(), n) of the lit-record values, zero in dark records."""
        picked = where[mask]
        out = np.zeros((len(picked), values.shape[1]))
        out[picked >= 0] = values[picked[picked >= 0]]
        return out

    layouts = sensor_layouts(scene)
    sets = []
    for k, (sensor, layout) in enumerate(zip(scene.sensors, layouts, strict=True)):
        cols = dc.sensor_slices[sensor.name]
        e_set, d_set = operated[:, cols], direct_open[:, cols]
        occupied = year_rows(e_set, occupancy.mask)
        direct_occupied = year_rows(d_set, occupancy.mask)
        areas = sensor_point_areas_m2(scene, sensor)
        m = _metrics(annual, occupied, direct_occupied, year_rows(e_set, daylight), areas)
        median = np.zeros(h)
        median[rows] = np.median(e_set, axis=1)
        sets.append(AnnualSensorSet(sensor.name, layout, occupied, direct_occupied, median, m))
        report("metrics", (k + 1) / len(scene.sensors))
    leed, leed_note = _leed(annual, scene, sets)
    glare = eye_glare(scene, sets)
    if glare is not None and dc.exitance_per_cd_m2 is not None:  # glare4: full DGP where needed
        from ..glare.annual_dgp import with_full_dgp

        glare = with_full_dgp(
            glare,
            scene,
            sets,
            occupancy.mask,
            sun,
            sky,
            dc,
            schedule,
            cache=geometry_cache,
            latitude_deg=weather.site.latitude_deg,
        )
    en17037 = None
    if scene.en17037 is not None:  # glare4: the annual en17037 section
        from ..glare.en17037 import annual_run_section

        def daylight_rows(name: str) -> np.ndarray:
            return year_rows(operated[:, dc.sensor_slices[name]], daylight)

        en17037 = annual_run_section(scene, daylight_rows, glare, weather.site, geometry_cache)
    times["metrics_s"] = time.perf_counter() - t
    times["total_s"] = time.perf_counter() - t0
    result = AnnualResult(
        scene=scene,
        annual=annual,
        weather=weather,
        occupancy=occupancy,
        groups=tuple(dc.groups),
        schedule=schedule,
        sets=tuple(sets),
        leed=leed,
        leed_note=leed_note,
        daylight_hours=daylight,
        patches=int(dc.patch_directions.shape[0]),
        sun_hours=len(light.sun_light.hours),
        dark_with_diffuse=int(sky.dark_with_diffuse),
        timings_s=times,
        glare=glare,
    )
    from ..result import annual_document

    object.__setattr__(result, "document", annual_document(result))
    if en17037 is not None:  # glare4
        result.document["en17037"] = en17037
    report("done", 1.0)
    return result
