"""Daylight coefficients by radiosity: the illuminance at every sensor per unit luminance of
every sky patch (Reinhart MF 1–4) and of the ground, split by window group (docs/annual.md,
"Daylight coefficients").

1. **Direct light per patch.** Each sky patch (and the ground) is a source of luminance
   1 cd/m² over its solid angle and 0 elsewhere. Its direct light on every room patch and
   sensor comes through every opening exactly as point-in-time daylight's does (the same
   receivers, rays, seeds and τ at incidence, through glazing both ways, past
   obstructions; ``engine.sources.sky_patches``), split by the window group of the opening
   it came through.
2. **One solve for all columns.** The columns are right-hand sides of the same system
   A B = ρE₀, A = I − ρK, with the same form factors. Up to ``DENSE_LU_MAX_PATCHES``
   patches A is factorised once (dense LU, LAPACK; n² × 8 B ≤ 128 MiB) and every column
   costs two triangular solves; beyond, block Jacobi over many columns at once
   (``engine.solve.jacobi_columns``, each column to the scene's relative tolerance),
   ``chunk`` columns at a time so that
   the solve's working memory stays under ``SOLVE_MEMORY_BYTES``. When the exitances are
   not wanted and there are fewer sensors than columns, the adjoint system Aᵀ Y = Gᵀ is
   solved instead (one column per sensor, whatever the subdivision and the number of
   groups): G A⁻¹ ρE₀ = Yᵀ ρE₀, the same numbers to the solver's tolerance.
3. **Gather** at the sensors as the pipeline does: E = E₀ + G B.

The result depends on geometry, materials and settings only — not on any sky, weather or
location — and is cached on disk (``cache_dir``) under a key of exactly those, the
subdivision and the groups, so a second weather file costs one matrix product
(``engine.annual.hourly.hourly_illuminance_lx(C.sensor_lx_per_cd_m2[g], S)``).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ..cache import GeometryCache, geometry_key
from ..errors import SceneError
from ..formfactors import patch_quadrature
from ..pipeline import cached_geometry, glazing_tracer, material_arrays, progress_reporter
from ..scene import ResolvedSettings, Scene
from ..sensors import stacked_sensors
from ..sky import reinhart_patches
from ..solve import jacobi_columns, system_matrix
from ..sources.sky_patches import reinhart_bins, sky_patch_direct

Progress = Callable[[str, float], None]
STAGE = "sky patches"
"""The progress stage this step reports (fraction 0..1)."""
FORMAT = 1
SOLVE_MEMORY_BYTES = 256 * 2**20
"""Working memory of the multi-column solve [B]: chunk = SOLVE_MEMORY_BYTES / (8 B × 6 n)
columns at a time (right-hand sides, iterate, next iterate and products, float64)."""
DENSE_LU_MAX_PATCHES = 4096
"""Up to this many patches the system is factorised once as a dense matrix (float32,
n² × 4 B: 64 MiB at 4096; the sidelit office's 3,100 patches: 0.42 s to factorise in
float32, 0.93 s in float64, on the loaded development machine, where block Jacobi took
12.8 s)."""
DENSE_LU_DTYPE = np.float32
"""Precision of the dense LU (``dense_factorisation``)."""


@dataclass(frozen=True, eq=False)
class DaylightCoefficients:
    """Sky daylight coefficients of a scene (CONTRACTS.md 1; module docstring).

    subdivision: Reinhart MF (1 = Tregenza)
    patch_directions: (p, 3) world unit vectors of the patch centres (scene north applied)
    patch_solid_angles_sr: (p,) [sr]
    groups: window-group names, the last "" (every opening in no group, and the open sky)
    sensor_lx_per_cd_m2: (k, n, p + 1) illuminance at each sensor per unit mean luminance
        of each sky patch; column p is the ground (direct through the openings +
        interreflected) [lx/(cd/m²)]
    sensor_names: the sensor sets' names, in scene order
    sensor_slices: sensor set name -> its rows of n
    exitance_per_cd_m2: (k, m, p + 1) room patch exitance [lm/m² per cd/m²], float32, only
        with ``with_exitance=True``
    key: the cache key (geometry + materials + settings + MF + groups)
    cache_hit: True when read from the cache; timings_s: seconds per step of this call
    solve: "forward" (one column per sky patch and group) or "adjoint" (one per sensor),
        and the solver ("dense LU", "block Jacobi")
    """

    subdivision: int
    patch_directions: np.ndarray
    patch_solid_angles_sr: np.ndarray
    groups: tuple[str, ...]
    sensor_lx_per_cd_m2: np.ndarray
    sensor_names: tuple[str, ...]
    sensor_slices: dict[str, slice]
    exitance_per_cd_m2: np.ndarray | None
    key: str
    cache_hit: bool = False
    timings_s: dict = field(default_factory=dict)
    solve: str = "forward"

    @property
    def n_patches(self) -> int:
        """p, the number of sky patches (the ground is column p)."""
        return len(self.patch_solid_angles_sr)

    def group(self, name: str) -> np.ndarray:
        """(n, p + 1) the coefficients of one window group [lx/(cd/m²)]."""
        return self.sensor_lx_per_cd_m2[self.groups.index(name)]

    @property
    def total(self) -> np.ndarray:
        """(n, p + 1) every group together [lx/(cd/m²)]."""
        return self.sensor_lx_per_cd_m2.sum(axis=0)


# ------------------------------------------------------------------ window groups


def group_names(window_groups: Mapping[str, Sequence[str]] | None) -> tuple[str, ...]:
    """The groups axis: the given group names, then "" (CONTRACTS.md, top)."""
    return (*(window_groups or {}), "")


def opening_group_of_cells(ds, window_groups: Mapping[str, Sequence[str]] | None) -> np.ndarray:
    """(cells,) the group index of each opening cell of ``ds`` (``engine.daylight``): the
    group listing its opening's name, else the last group "".

    SceneError (path ``window_groups.<group>``) for an empty or reserved group name, an
    empty group, a name that is no opening of the scene, or an opening in two groups.
    """
    groups = dict(window_groups or {})
    known = set(ds.opening_name)
    index_of: dict[str, int] = {}
    for g, (name, openings) in enumerate(groups.items()):
        where = ("window_groups", name)
        if not isinstance(name, str) or name == "":
            raise SceneError(where, "a window group needs a non-empty name ('' is the openings in no group)")
        if isinstance(openings, str) or len(openings) == 0:
            raise SceneError(where, "must list at least one opening name (a list of strings)")
        for opening in openings:
            if opening not in known:
                raise SceneError(
                    where,
                    f"{opening!r} is not an opening of the scene (apertures, transmitting surfaces "
                    f"and holes: {', '.join(sorted(known)) or 'none'})",
                )
            if opening in index_of and index_of[opening] != g:
                other = list(groups)[index_of[opening]]
                raise SceneError(where, f"opening {opening!r} is already in window group {other!r}")
            index_of[opening] = g
    last = len(groups)
    of_opening = np.array([index_of.get(name, last) for name in ds.opening_name], dtype=np.int64)
    return of_opening[ds.cell_opening] if len(of_opening) else np.zeros(0, dtype=np.int64)


# ------------------------------------------------------------------ cache


def coefficients_key(
    scene: Scene,
    settings: ResolvedSettings,
    subdivision: int,
    window_groups: Mapping[str, Sequence[str]] | None,
    with_exitance: bool,
) -> str:
    """SHA-256 of what the coefficients depend on: the geometry key (engine code,
    surfaces, sensors, ray settings, glazing), every material, the solver settings, the
    scene's north, the subdivision, the window groups (in order) and whether exitances are
    kept. Not the sky, the weather or the location."""
    doc = {
        "kind": "daylight_coefficients",
        "format": FORMAT,
        "geometry": geometry_key(scene, settings),
        "materials": {
            k: [m.reflectance, m.transmittance, m.transmission_model] for k, m in scene.materials.items()
        },
        "solve": [settings.solver, settings.tolerance, settings.max_iterations],
        "north_deg": scene.north_deg,
        "subdivision": int(subdivision),
        "groups": [[name, list(openings)] for name, openings in (window_groups or {}).items()],
        "with_exitance": bool(with_exitance),
    }
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _cache_path(cache_dir: str | Path, key: str) -> Path:
    return Path(cache_dir) / f"daylight-coefficients-{key}.npz"


def save_coefficients(dc: DaylightCoefficients, path: str | Path) -> Path:
    """Write ``dc`` as an ``.npz`` (arrays and a JSON ``meta``, no pickle), atomically."""
    path = Path(path)
    meta = {
        "format": FORMAT,
        "key": dc.key,
        "subdivision": dc.subdivision,
        "groups": list(dc.groups),
        "sensor_names": list(dc.sensor_names),
        "sensor_slices": {k: [s.start, s.stop] for k, s in dc.sensor_slices.items()},
        "solve": dc.solve,
    }
    arrays = {
        "patch_directions": dc.patch_directions,
        "patch_solid_angles_sr": dc.patch_solid_angles_sr,
        "sensor_lx_per_cd_m2": dc.sensor_lx_per_cd_m2,
        "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
    }
    if dc.exitance_per_cd_m2 is not None:
        arrays["exitance_per_cd_m2"] = dc.exitance_per_cd_m2
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)
    return path


def load_coefficients(path: str | Path) -> DaylightCoefficients:
    """Read what ``save_coefficients`` wrote (``cache_hit`` True)."""
    with np.load(Path(path), allow_pickle=False) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        if meta.get("format") != FORMAT:
            raise ValueError(
                f"{path}: coefficients format {meta.get('format')!r}, this reader knows {FORMAT}"
            )
        return DaylightCoefficients(
            subdivision=int(meta["subdivision"]),
            patch_directions=z["patch_directions"],
            patch_solid_angles_sr=z["patch_solid_angles_sr"],
            groups=tuple(meta["groups"]),
            sensor_lx_per_cd_m2=z["sensor_lx_per_cd_m2"],
            sensor_names=tuple(meta["sensor_names"]),
            sensor_slices={k: slice(a, b) for k, (a, b) in meta["sensor_slices"].items()},
            exitance_per_cd_m2=z["exitance_per_cd_m2"] if "exitance_per_cd_m2" in z.files else None,
            key=meta["key"],
            cache_hit=True,
            solve=meta["solve"],
        )


# ------------------------------------------------------------------ solve


def dense_factorisation(
    arrival: sp.csr_matrix | Callable[[], sp.csr_matrix],
    rho: np.ndarray,
    *,
    cache: GeometryCache | None = None,
    cache_key: str | None = None,
):
    """scipy's LU (lu, piv) of A = I − ρK as a dense ``DENSE_LU_DTYPE`` matrix; ``arrival``
    is K (n, n) or a function that builds it (called only when the cache has no LU).

    The dense LU is single precision: A = I − ρK is well conditioned (ρ < 1, K a
    contraction: κ about (1 + ρ_max)/(1 − ρ_max), 9 at ρ 0.8), so float32's rounding (6e-8)
    leaves the solution within a few 1e-7 of the float64 one — below the point-in-time
    solver's own tolerance (1e-6) — at half the time and memory of float64
    (tests/engine/annual/test_coefficients.py checks it against a float64 sparse LU).

    cache, cache_key: an in-memory ``GeometryCache`` and the geometry's key (``art.key``):
    the factorisation is kept among the cache's extras under that key and ρ, so the sky
    coefficients and the annual sun of one run factorise the system once (n² × 4 B held:
    38 MB at the sidelit office's 3,100 patches)."""
    rho = np.asarray(rho, dtype=float)
    key = _system_key("dense-lu", cache, cache_key, rho)
    if key is not None:
        known = cache.get_extra(key)
        if known is not None:
            return known
    if callable(arrival):  # built only on a cache miss
        arrival = arrival()
    arrival = sp.csr_matrix(arrival)
    if not arrival.has_canonical_format:
        arrival = arrival.copy()
        arrival.sum_duplicates()
    n = arrival.shape[0]
    rows = np.repeat(np.arange(n), np.diff(arrival.indptr))
    # A = I − diag(ρ) K from K's entries, in Fortran order: LAPACK factorises it in place
    # (no copy; the same LU bit for bit). Its first touch no longer waits for huge-page
    # compaction: ``import engine`` declines numpy's advice (engine/memory.py).
    dense = np.zeros((n, n), dtype=DENSE_LU_DTYPE, order="F")
    dense[rows, arrival.indices] = -rho[rows] * arrival.data
    dense[np.diag_indices(n)] += 1.0
    lu = scipy.linalg.lu_factor(dense, overwrite_a=True, check_finite=False)
    if key is not None:
        cache.put_extra(key, lu)
    return lu


def _system_key(kind: str, cache: GeometryCache | None, cache_key: str | None, rho: np.ndarray) -> str | None:
    """The cache extra's key of something derived from the system A = I − ρK of the
    geometry ``cache_key`` (its dense LU, its adjoint solution), None without a cache."""
    if cache is None or cache_key is None:
        return None
    digest = hashlib.sha256(np.ascontiguousarray(rho, dtype=float).tobytes()).hexdigest()[:16]
    return f"{kind}:{np.dtype(DENSE_LU_DTYPE).name}:{cache_key}:{digest}"


def adjoint_gather(
    lu,
    gather: sp.spmatrix,
    rho: np.ndarray,
    *,
    cache: GeometryCache | None = None,
    cache_key: str | None = None,
) -> np.ndarray:
    """Y = A⁻ᵀ Gᵀ (n, s) in the LU's precision: the adjoint solution of every sensor
    (``dense_factorisation``'s (lu, piv) of A = I − ρK; gather: G (s, n) [lx per lm/m²]).

    Both the sky coefficients (``solve_columns``) and the annual sun
    (``engine.annual.sun.reflected_at_sensors``) need exactly this (G A⁻¹ E = Yᵀ E for any
    right-hand sides E): with ``cache`` and ``cache_key`` (as ``dense_factorisation``'s) it
    is kept among the cache's extras, so one run solves it once (n × s × 4 B: 2 MB at the
    sidelit office's 3,100 patches and 167 sensors). The same numbers as solving it again,
    bit for bit: the same LU and the same right-hand sides."""
    key = _system_key("adjoint-gather", cache, cache_key, rho)
    if key is not None:
        known = cache.get_extra(key)
        if known is not None:
            return known
    dtype = lu[0].dtype
    y = scipy.linalg.lu_solve(
        lu, sp.csr_matrix(gather).T.astype(dtype).toarray(), trans=1, check_finite=False
    )
    if key is not None:
        cache.put_extra(key, y)
    return y


def _multi_solver(
    arrival: sp.csr_matrix,
    rho: np.ndarray,
    settings: ResolvedSettings,
    dense_max_patches: int,
    transpose: bool,
    cache: GeometryCache | None = None,
    cache_key: str | None = None,
):
    """(x = A⁻¹ b, or A⁻ᵀ b with ``transpose``, for b (n, c); its name): a dense LU
    factorised once up to ``dense_max_patches`` (``dense_factorisation``), else block
    Jacobi whatever the scene's solver (each column stops at its own relative residual
    ``tolerance``, as ``jacobi_columns`` does)."""
    if arrival.shape[0] <= dense_max_patches:
        lu = dense_factorisation(arrival, rho, cache=cache, cache_key=cache_key)

        def solve_dense(b):
            x = scipy.linalg.lu_solve(lu, b.astype(DENSE_LU_DTYPE), trans=int(transpose), check_finite=False)
            return x.astype(float)

        return solve_dense, "dense LU"
    a = system_matrix(arrival, rho)
    m = a.T.tocsr() if transpose else a

    def solve(b):
        x = np.zeros_like(b)
        for k, r in enumerate(jacobi_columns(m, b, settings.tolerance, settings.max_iterations)):
            x[:, k] = r.exitance_lm_m2
        return x

    return solve, "block Jacobi"


def solve_columns(
    arrival: sp.csr_matrix,
    rho: np.ndarray,
    direct_patches: Sequence[sp.csr_matrix],
    gather: sp.csr_matrix,
    settings: ResolvedSettings,
    *,
    with_exitance: bool = False,
    report: Callable[[float], None] | None = None,
    memory_bytes: int = SOLVE_MEMORY_BYTES,
    dense_max_patches: int | None = None,
    cache: GeometryCache | None = None,
    cache_key: str | None = None,
) -> tuple[np.ndarray, np.ndarray | None, str]:
    """Interreflected light at the sensors for every column of every group.

    arrival: K (n, n); rho: (n,) [-]; direct_patches: per group, E₀ (n, c) [lx per unit of
    the column's source]; gather: G (s, n) [lx per lm/m²]
    dense_max_patches: ``DENSE_LU_MAX_PATCHES`` when None; cache, cache_key: where the
    dense LU is kept and found (``dense_factorisation``)
    returns (indirect (k, s, c) = G B [lx per unit], exitance (k, n, c) float32 B or None,
    how: "forward" | "adjoint" and the solver, e.g. "adjoint, dense LU")
    """
    dense = DENSE_LU_MAX_PATCHES if dense_max_patches is None else dense_max_patches
    tell = report or (lambda fraction: None)
    rho = np.asarray(rho, dtype=float)
    n = len(rho)
    k = len(direct_patches)
    c = direct_patches[0].shape[1]
    s = gather.shape[0]
    indirect = np.zeros((k, s, c))
    exitance = np.zeros((k, n, c), dtype=np.float32) if with_exitance else None
    chunk = max(1, int(memory_bytes // (8 * 6 * max(n, 1))))
    cols = [(g, j) for g, e in enumerate(direct_patches) for j in np.flatnonzero(np.diff(e.tocsc().indptr))]
    if not cols:
        return indirect, exitance, "forward"
    if not with_exitance and s < len(cols):
        e_t = [e.T.tocsr() for e in direct_patches]
        if n <= dense and s <= chunk:  # Y of all sensors at once, kept for the annual sun
            lu = dense_factorisation(arrival, rho, cache=cache, cache_key=cache_key)
            ry = rho[:, None] * adjoint_gather(lu, gather, rho, cache=cache, cache_key=cache_key).astype(
                float
            )
            for g, et in enumerate(e_t):
                indirect[g] = (et @ ry).T
            tell(1.0)
            return indirect, exitance, "adjoint, dense LU"
        solve, name = _multi_solver(arrival, rho, settings, dense, True, cache, cache_key)
        g_t = gather.T.tocsc()
        for lo in range(0, s, chunk):
            hi = min(lo + chunk, s)
            ry = rho[:, None] * solve(g_t[:, lo:hi].toarray())  # ρ Y for these sensors
            for g, et in enumerate(e_t):
                indirect[g, lo:hi] = (et @ ry).T
            tell(hi / s)
        return indirect, exitance, f"adjoint, {name}"
    solve, name = _multi_solver(arrival, rho, settings, dense, False, cache, cache_key)
    csc = [e.tocsc() for e in direct_patches]
    for lo in range(0, len(cols), chunk):
        part = cols[lo : lo + chunk]
        rhs = np.empty((n, len(part)))
        for q, (g, j) in enumerate(part):
            rhs[:, q] = csc[g][:, j].toarray()[:, 0]
        b = solve(rho[:, None] * rhs)
        gb = gather @ b
        for q, (g, j) in enumerate(part):
            indirect[g, :, j] = gb[:, q]
            if exitance is not None:
                exitance[g, :, j] = b[:, q]
        tell(min(lo + chunk, len(cols)) / len(cols))
    return indirect, exitance, f"forward, {name}"


# ------------------------------------------------------------------ the step


def daylight_coefficients(
    scene: Scene,
    *,
    subdivision: int = 1,
    window_groups: Mapping[str, Sequence[str]] | None = None,
    with_exitance: bool = False,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    cache_dir: str | Path | None = None,
    cache: GeometryCache | None = None,
) -> DaylightCoefficients:
    """The scene's sky daylight coefficients (module docstring; CONTRACTS.md 1).

    subdivision: Reinhart MF (1 = Tregenza's 145 patches … 4 = 2305); window_groups:
    group name -> opening names (apertures, transmitting surfaces, holes); with_exitance:
    keep the room patches' exitance per column (float32); progress(stage, fraction):
    stage "sky patches" (and the geometry's own stages when the form factors are built);
    cancel: polled at every report, CancelledError when it returns True; cache_dir: where
    the geometry artefact and the coefficients are kept (nothing cached when None);
    cache: a GeometryCache to share with the annual sun (``sun.hourly_sun_light``'s): the
    geometry artefact and the system's dense LU stay in its memory (default: one over
    ``cache_dir``).
    """
    report = progress_reporter(progress, cancel)
    settings = scene.settings.resolved()
    bin_of, n_bins = reinhart_bins(subdivision, scene.north_deg)  # validates subdivision
    key = coefficients_key(scene, settings, subdivision, window_groups, with_exitance)
    t0 = time.perf_counter()
    report(STAGE, 0.0)
    path = _cache_path(cache_dir, key) if cache_dir is not None else None
    if path is not None and path.exists():
        try:
            dc = load_coefficients(path)
        except (OSError, ValueError, KeyError, json.JSONDecodeError):
            path.unlink(missing_ok=True)  # a damaged entry is rebuilt
        else:
            if dc.key == key:
                report(STAGE, 1.0)
                return DaylightCoefficients(
                    **{**dc.__dict__, "timings_s": {"cache_hit_s": time.perf_counter() - t0}}
                )
    times: dict[str, float] = {}
    t = time.perf_counter()
    if cache is None and cache_dir is not None:
        cache = GeometryCache(cache_dir)
    art = cached_geometry(scene, settings, cache, progress=report)
    times["geometry_s"] = time.perf_counter() - t
    patches = art.patches
    ds = glazing_tracer(scene, art)
    cell_group = opening_group_of_cells(ds, window_groups)
    groups = group_names(window_groups)
    rho, _ = material_arrays(scene, patches)
    sensor_pts, sensor_nrm, slices = stacked_sensors(art.layouts)

    t = time.perf_counter()
    direct = sky_patch_direct(
        settings,
        ds,
        patches,
        patch_quadrature(patches),
        sensor_pts,
        sensor_nrm,
        (bin_of, n_bins),
        cell_group,
        len(groups),
        progress=lambda f: report(STAGE, 0.5 * f),
    )
    times["direct_s"] = time.perf_counter() - t
    t = time.perf_counter()
    arrival = art.form_factors.arrival_operator(patches.area_m2)
    indirect, exitance, how = solve_columns(
        arrival,
        rho,
        direct.patches,
        art.gather.weights,
        settings,
        with_exitance=with_exitance,
        report=lambda f: report(STAGE, 0.5 + 0.5 * f),
        cache=cache,
        cache_key=art.key,
    )
    times["solve_s"] = time.perf_counter() - t
    directions, solid = reinhart_patches(subdivision, scene.north_deg)
    times["total_s"] = time.perf_counter() - t0
    dc = DaylightCoefficients(
        subdivision=int(subdivision),
        patch_directions=directions,
        patch_solid_angles_sr=solid,
        groups=groups,
        sensor_lx_per_cd_m2=direct.sensors + indirect,
        sensor_names=tuple(lay.name for lay in art.layouts),
        sensor_slices=slices,
        exitance_per_cd_m2=exitance,
        key=key,
        timings_s=times,
        solve=how,
    )
    if path is not None:
        save_coefficients(dc, path)
    report(STAGE, 1.0)
    return dc


__all__ = [
    "DENSE_LU_DTYPE",
    "DENSE_LU_MAX_PATCHES",
    "SOLVE_MEMORY_BYTES",
    "STAGE",
    "DaylightCoefficients",
    "adjoint_gather",
    "coefficients_key",
    "daylight_coefficients",
    "dense_factorisation",
    "group_names",
    "load_coefficients",
    "opening_group_of_cells",
    "save_coefficients",
    "solve_columns",
]
