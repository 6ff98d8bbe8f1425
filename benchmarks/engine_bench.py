"""Engine benchmark: form-factor throughput against raw Embree, solve, end to end, memory,
and geometry reuse, for a furnished office at ≈1k, 5k, 20k and 50k patches.

    python benchmarks/engine_bench.py            # the full tables (several minutes)
    python benchmarks/engine_bench.py --quick    # a smoke run, one small size (< 20 s)
    python benchmarks/engine_bench.py --profile 20000   # cProfile of the form-factor stage

Each patch count runs in a fresh child process (multiprocessing "spawn"), so the peak
RSS it reports is that size's own high-water mark. Within the child, ``simulate()`` runs
several times (medians are printed); then the same rays the form-factor stage traces are
generated up front (not timed) and traced by plain ``RayTracer.intersect`` and by
``RayTracer.map_chunks`` + ``intersect_serial``: the better of the two is the raw Embree
throughput that the form-factor stage's rays/s is divided by. Ratios are always against a
baseline measured in the same run on the same machine.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import io
import json
import os
import platform
import pstats
import resource
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from engine.cache import GeometryCache  # noqa: E402
from engine.formfactors import PatchSampler, hemisphere_form_factors  # noqa: E402
from engine.patches import build_patches  # noqa: E402
from engine.pipeline import simulate  # noqa: E402
from engine.rays import CHUNK_RAYS, RayTracer, ray_offset_m  # noqa: E402
from engine.rooms import desk_surfaces, office  # noqa: E402
from engine.sampling import Frames, ShiftedSobol  # noqa: E402
from engine.scene import Scene  # noqa: E402

# target patch count -> patch_size_m giving about that many patches in ``furnished_office``
# (measured; the actual counts are printed)
SIZES = {1000: 0.58, 5000: 0.25, 20000: 0.123, 50000: 0.076}
# simulate() runs per size: at least 3 except at 50k, where each run costs ~30 s on 2 cores
REPEATS = {1000: 5, 5000: 3, 20000: 3, 50000: 2}
RAW_REPEATS = 3  # at most this many (raw trace, form-factor stage) pairs per size
RAW_MAX_RAYS = 1 << 23  # raw-throughput rays per size (a subset of patches above this)
RATIO_TARGET = 0.8
E2E_TARGET_S = 10.0
E2E_TARGET_PATCHES = 20000
MIB = 1 << 20
# simulate() stages in the result document's timings_s ("other" = total − these)
STAGES = ("patches", "form_factors", "sensor_rays", "direct", "solve", "sensors")


# ------------------------------------------------------------------ scene


def furnished_office(
    patch_size_m: float, rays_per_patch: int | None = None, rows: int = 3, cols: int = 3
) -> dict:
    """A 9 × 8 × 3 m office with 3 × 4 ceiling panels and a rows × cols grid of desks.

    Built on ``engine.rooms.office``; each desk has a two-sided top and modesty panel, and
    the "desk centres" sensor set has one point per desk. Returns a scene document (dict).
    """
    width_m, depth_m = 9.0, 8.0
    doc = office(
        width_m=width_m, depth_m=depth_m, height_m=3.0, panels=(3, 4), desks=0, patch_size_m=patch_size_m
    )
    doc["name"] = "furnished office (benchmark)"
    centres = []
    for i in range(cols):
        for j in range(rows):
            x_m = width_m * (i + 0.5) / cols - 0.8
            y_m = depth_m * (j + 0.5) / rows - 0.4
            doc["surfaces"] += desk_surfaces(f"desk {i + 1}-{j + 1}", x_m, y_m)
            centres.append([x_m + 0.8, y_m + 0.4, 0.75])
    doc["sensors"][1]["points"] = centres
    if rays_per_patch is not None:
        doc["settings"]["rays_per_patch"] = rays_per_patch
    return doc


def with_material_change(doc: dict) -> dict:
    """The same scene with only the wall reflectance changed (0.5 -> 0.6)."""
    out = copy.deepcopy(doc)
    out["materials"]["wall"]["reflectance"] = 0.6
    return out


def with_flux_change(doc: dict) -> dict:
    """The same scene with only every luminaire's flux changed (× 1.5)."""
    out = copy.deepcopy(doc)
    for lum in out["luminaires"]:
        lum["flux_lm"] *= 1.5
    return out


# ------------------------------------------------------------------ machine and memory


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo ("unknown" elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info() -> dict:
    """Cores, CPU model and library versions of this machine."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        usable = os.cpu_count()
    versions = {}
    for dist in ("numpy", "scipy", "embreex", "trimesh"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = "absent"
    return {
        "cpu": cpu_model(),
        "logical_cores": os.cpu_count(),
        "usable_cores": usable,
        "tracer_threads": RayTracer(np.zeros((0, 3)), np.zeros((0, 3), dtype=int)).threads,
        "python": platform.python_version(),
        "platform": platform.platform(),
        **versions,
    }


def load_line(before: tuple, after: tuple) -> str:
    """The results files' load-average line: before and after (1, 5, 15 min), with a
    warning when the machine was not idle at the start (1-minute load above 0.5)."""
    b, a = (", ".join(f"{x:.2f}" for x in xs) for xs in (before, after))
    busy = "  — WARNING: the machine was busy; times are pessimistic, re-run on an idle machine"
    return f"load average (1, 5, 15 min) before: {b}; after: {a}" + (busy if before[0] > 0.5 else "")


def peak_rss_mib() -> float:
    """This process's resident-set high-water mark [MiB] (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


# ------------------------------------------------------------------ raw Embree throughput


def form_factor_rays(
    patches, rays_per_patch: int, seed: int, max_rays: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """The rays the hemisphere form-factor stage traces, precomputed (emitter-major).

    Same sampler as ``hemisphere_form_factors`` (scrambled Sobol' with a per-patch shift,
    stratified points on the patch, cosine-weighted directions, the same origin offset).
    Above ``max_rays`` a seeded random subset of patches keeps all its rays.

    returns (origins_m (m, 3) float32, directions (m, 3) float32, patches used)
    """
    n, r = patches.n_patches, int(rays_per_patch)
    samples = ShiftedSobol(r, 5, n, seed, stream=1)
    sampler = PatchSampler(patches)
    frames = Frames(patches.normal)
    offset = np.float32(ray_offset_m(patches.diagonal_m))
    idx = np.arange(n)
    if n * r > max_rays:
        keep = max(1, max_rays // r)
        idx = np.sort(np.random.default_rng(seed).choice(n, keep, replace=False))
    origins = np.empty((len(idx) * r, 3), dtype=np.float32)
    directions = np.empty_like(origins)
    block = max(1, CHUNK_RAYS // r)
    for a in range(0, len(idx), block):
        sub = idx[a : a + block]
        u0, u1, u2, u3, u4 = samples.dims(sub, (0, 1, 2, 3, 4))
        o = sampler.points(sub, u0, u1, u2) + offset * frames.normal[sub, None, :]
        sl = slice(a * r, (a + len(sub)) * r)
        origins[sl] = o.reshape(-1, 3)
        directions[sl] = frames.cosine_directions(sub, u3, u4).reshape(-1, 3)
    return origins, directions, len(idx)


def timed(fn) -> tuple[float, float, object]:
    """(wall seconds, process CPU seconds, result) of ``fn()``; CPU ÷ wall = cores kept busy."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def raw_traces(tracer: RayTracer, origins_m: np.ndarray, directions: np.ndarray) -> dict:
    """Plain multi-threaded closest-hit tracing of precomputed rays: {name: (wall_s, cpu_s)}.

    ``intersect``: RayTracer.intersect (hit triangle and distance);
    ``chunks``: RayTracer.map_chunks over CHUNK_RAYS-ray chunks of intersect_serial
    (hit triangle only) — the kernel the form-factor stage calls.
    """
    m = len(origins_m)

    def chunk(a: int, b: int) -> None:
        tracer.intersect_serial(origins_m[a:b], directions[a:b])

    runs = {
        "intersect": lambda: tracer.intersect(origins_m, directions),
        "chunks": lambda: tracer.map_chunks(chunk, m, CHUNK_RAYS),
    }
    return {name: timed(fn)[:2] for name, fn in runs.items()}


def paired_stage_and_raw(patches, rays_per_patch: int, seed: int, raw_max_rays: int, repeats: int) -> dict:
    """Raw Embree and the form-factor stage back to back, ``repeats`` times, one tracer.

    Pairing keeps the ratio honest on a machine whose load drifts: each ratio divides the
    stage's rays/s by the raw rays/s measured seconds before it. Returns medians.
    """
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    o, d, used = form_factor_rays(patches, rays_per_patch, seed, raw_max_rays)
    tracer.intersect_serial(o[:1024], d[:1024])  # commit the BVH first
    ff_rays = patches.n_patches * rays_per_patch
    rows = []
    nnz = 0
    for _ in range(repeats):
        raw = raw_traces(tracer, o, d)
        wall, cpu, ff = timed(lambda: hemisphere_form_factors(patches, tracer, rays_per_patch, seed))
        nnz = ff.matrix.nnz
        del ff
        best = max(len(o) / w for w, _ in raw.values())
        rows.append(
            {
                "raw_intersect_rays_per_s": len(o) / raw["intersect"][0],
                "raw_chunks_rays_per_s": len(o) / raw["chunks"][0],
                "raw_cores_busy": raw["chunks"][1] / raw["chunks"][0],
                "ff_s": wall,
                "ff_rays_per_s": ff_rays / wall,
                "ff_cores_busy": cpu / wall,
                "ratio": (ff_rays / wall) / best,
            }
        )
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    return {**med, "pairs": repeats, "raw_rays": len(o), "raw_patches": used, "ff_nnz": nnz}


def bvh_build_s(patches) -> float:
    """Seconds to build the tracer and commit its BVH (Embree commits on the first query)."""
    t = time.perf_counter()
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    tracer.intersect_serial(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))
    return time.perf_counter() - t


# ------------------------------------------------------------------ cases (run in children)


def size_case(patch_size_m: float, repeats: int, rays_per_patch: int | None, raw_max_rays: int) -> dict:
    """One patch count: simulate() ``repeats`` times, then raw Embree on the same scene."""
    doc = furnished_office(patch_size_m, rays_per_patch)
    scene = Scene.model_validate(doc)
    base_mib = peak_rss_mib()
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        sol = simulate(scene)
        e2e = time.perf_counter() - t
        runs.append({**sol.document["timings_s"], "end_to_end": e2e})
        counts = sol.document["counts"]
        iterations = sol.solve.iterations
        patches = sol.patches
        del sol
        runs[-1]["other"] = runs[-1]["total"] - sum(runs[-1].get(k, 0.0) for k in STAGES)
    peak_mib = peak_rss_mib()  # before the raw rays are allocated
    settings = scene.settings.resolved()
    bvh_s = bvh_build_s(patches)
    paired = paired_stage_and_raw(
        patches, settings.rays_per_patch, settings.seed, raw_max_rays, min(repeats, RAW_REPEATS)
    )
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    return {
        "patch_size_m": patch_size_m,
        "patches": counts["patches"],
        "triangles": counts["triangles"],
        "rays_per_patch": settings.rays_per_patch,
        "form_factor_rays": counts["form_factor_rays"],
        "sensor_rays": counts["sensor_rays"],
        "solver": settings.solver,
        "iterations": iterations,
        "runs": len(runs),
        "median_s": med,
        "all_runs_s": runs,
        "bvh_build_s": bvh_s,
        "paired": paired,
        "base_rss_mib": base_mib,
        "peak_rss_mib": peak_mib,
    }


def reuse_case(patch_size_m: float, repeats: int, rays_per_patch: int | None) -> dict:
    """Cold run, then material-only and flux-only changes through one in-memory cache."""
    doc = furnished_office(patch_size_m, rays_per_patch)
    variants = {
        "cold": Scene.model_validate(doc),
        "material changed": Scene.model_validate(with_material_change(doc)),
        "flux changed": Scene.model_validate(with_flux_change(doc)),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    reused: dict[str, list[bool]] = {k: [] for k in variants}
    patches = 0
    for _ in range(repeats):
        cache = GeometryCache()  # a fresh cache: the first run of each repetition is cold
        for name, scene in variants.items():
            t = time.perf_counter()
            sol = simulate(scene, cache=cache)
            times[name].append(time.perf_counter() - t)
            reused[name].append(bool(sol.document["counts"]["geometry_reused"]))
            patches = sol.patches.n_patches
            del sol
    return {
        "patches": patches,
        "runs": repeats,
        "median_s": {k: statistics.median(v) for k, v in times.items()},
        "reused": {k: all(v) if k != "cold" else any(v) for k, v in reused.items()},
    }


def in_child(fn, *args):
    """Run ``fn(*args)`` in a fresh spawned process and return its result."""
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


# ------------------------------------------------------------------ printing


def format_table(headers: list[str], rows: list[list[str]]) -> str:
    """A right-aligned plain-text table."""
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(headers)]
    line = "  ".join("-" * w for w in widths)
    out = ["  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True)), line]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(out)


def _m(x: float) -> str:
    """Millions with two decimals."""
    return f"{x / 1e6:.2f}M"


def size_table(results: list[dict]) -> str:
    """Table 1: one row per patch count."""
    headers = [
        "patches",
        "runs",
        "ff rays",
        "ff [s]",
        "ff rays/s",
        "paired ff rays/s",
        "raw intersect/s",
        "raw chunks/s",
        "ratio",
        "solve [s]",
        "iters",
        "e2e [s]",
        "peak RSS [MiB]",
        "Δ RSS [MiB]",
        "B/(patch·ray)",
    ]
    rows = []
    for r in results:
        ff_s = r["median_s"]["form_factors"]
        p = r["paired"]
        delta = r["peak_rss_mib"] - r["base_rss_mib"]
        rows.append(
            [
                str(r["patches"]),
                str(r["runs"]),
                _m(r["form_factor_rays"]),
                f"{ff_s:.3f}",
                _m(r["form_factor_rays"] / ff_s),
                _m(p["ff_rays_per_s"]),
                _m(p["raw_intersect_rays_per_s"]),
                _m(p["raw_chunks_rays_per_s"]),
                f"{p['ratio']:.2f}",
                f"{r['median_s']['solve']:.3f}",
                str(r["iterations"]),
                f"{r['median_s']['end_to_end']:.2f}",
                f"{r['peak_rss_mib']:.0f}",
                f"{delta:.0f}",
                f"{delta * MIB / r['form_factor_rays']:.1f}",
            ]
        )
    return format_table(headers, rows)


def stage_table(results: list[dict]) -> str:
    """Table 1b: median seconds per simulate() stage, BVH build, and the paired run's details.

    "other" is total minus the timed stages (per run, then the median): mostly the energy
    balance's source-loss rays and the result document. "cores busy" is process CPU time ÷
    wall time during the paired form-factor stage and raw trace.
    """
    headers = ["patches", *(f"{s} [s]" for s in STAGES), "other [s]", "total [s]"]
    headers += ["bvh build [s]", "raw rays (patches)", "pairs", "cores busy ff/raw", "F nnz/row"]
    rows = []
    for r in results:
        p = r["paired"]
        rows.append(
            [
                str(r["patches"]),
                *(f"{r['median_s'].get(s, float('nan')):.3f}" for s in STAGES),
                f"{r['median_s']['other']:.3f}",
                f"{r['median_s']['total']:.3f}",
                f"{r['bvh_build_s']:.3f}",
                f"{_m(p['raw_rays'])} ({p['raw_patches']})",
                str(p["pairs"]),
                f"{p['ff_cores_busy']:.2f}/{p['raw_cores_busy']:.2f}",
                f"{p['ff_nnz'] / r['patches']:.0f}",
            ]
        )
    return format_table(headers, rows)


def reuse_table(r: dict) -> str:
    """Table 2: geometry reuse through one in-memory GeometryCache."""
    cold = r["median_s"]["cold"]
    rows = []
    for name, t in r["median_s"].items():
        saving = (
            "1.0× (baseline)" if name == "cold" else f"{cold / t:.1f}× ({100 * (1 - t / cold):.0f}% saved)"
        )
        rows.append([name, f"{t:.3f}", "yes" if r["reused"][name] else "no", saving])
    return format_table(["run", "e2e [s]", "geometry reused", "cold ÷ this"], rows)


def targets(results: list[dict]) -> list[str]:
    """One line per target: met or not, with the figure."""
    lines = []
    for r in results:
        ratio = r["paired"]["ratio"]
        verdict = "met" if ratio >= RATIO_TARGET else "NOT met"
        lines.append(f"  ratio ≥ {RATIO_TARGET} at {r['patches']} patches: {ratio:.2f} — {verdict}")
    near = [r for r in results if abs(r["patches"] - E2E_TARGET_PATCHES) < 0.2 * E2E_TARGET_PATCHES]
    for r in near:
        e2e = r["median_s"]["end_to_end"]
        verdict = "met" if e2e < E2E_TARGET_S else "NOT met"
        lines.append(
            f"  end to end < {E2E_TARGET_S:.0f} s at {r['patches']} patches: {e2e:.2f} s — {verdict}"
        )
    if len(results) >= 2:
        per = [(r["peak_rss_mib"] - r["base_rss_mib"]) * MIB / r["form_factor_rays"] for r in results]
        lines.append(
            "  memory per (patch × ray) across sizes: "
            + ", ".join(f"{p:.1f}" for p in per)
            + " B (constant = linear in patches × rays)"
        )
    return lines


# ------------------------------------------------------------------ profile


def profile_form_factors(target_patches: int, rays_per_patch: int | None, top: int = 25) -> str:
    """cProfile of the hemisphere form-factor stage on one thread, plus 1- vs n-thread times.

    cProfile sees only the thread it runs on, so the profiled run uses a one-thread tracer:
    then every numpy step and every Embree call of the stage lands in the profile.
    """
    ps = SIZES.get(target_patches, SIZES[20000])
    scene = Scene.model_validate(furnished_office(ps, rays_per_patch))
    settings = scene.settings.resolved()
    patches = build_patches(scene, settings.patch_size_m)
    r, seed = settings.rays_per_patch, settings.seed
    lines = [f"form-factor stage profile: {patches.n_patches} patches × {r} rays"]
    multi = RayTracer(patches.vertices_m, patches.triangles)
    single = RayTracer(patches.vertices_m, patches.triangles, threads=1)
    for tracer in (multi, single):
        tracer.intersect_serial(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))
        t = time.perf_counter()
        hemisphere_form_factors(patches, tracer, r, seed)
        dt = time.perf_counter() - t
        rate = patches.n_patches * r / dt
        lines.append(f"  {tracer.threads} thread(s), BVH committed: {dt:.3f} s, {_m(rate)} rays/s")
    prof = cProfile.Profile()
    prof.enable()
    hemisphere_form_factors(patches, single, r, seed)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    lines.append(buf.getvalue())
    return "\n".join(lines)


# ------------------------------------------------------------------ main


RESULTS = ROOT / "benchmarks" / "results" / "engine_bench.md"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: the 1k size only, fewer runs (< 20 s)")
    ap.add_argument(
        "--sizes", type=int, nargs="+", choices=sorted(SIZES), help="target patch counts (default: all)"
    )
    ap.add_argument("--repeats", type=int, help="simulate() runs per size (default: 5/3/3/2)")
    ap.add_argument("--rays-per-patch", type=int, help="override the 'standard' preset's rays per patch")
    ap.add_argument("--reuse-size", type=int, choices=sorted(SIZES), help="patch count of the reuse table")
    ap.add_argument("--json", type=Path, help="also write the raw figures here")
    ap.add_argument(
        "--out",
        type=Path,
        default=RESULTS,
        help=f"write the tables here (default {RESULTS.relative_to(ROOT)})",
    )
    ap.add_argument("--profile", type=int, metavar="PATCHES", help="profile the form-factor stage and exit")
    args = ap.parse_args(argv)
    lines: list[str] = []

    def say(text: str = "") -> None:  # print a table line and keep it for --out
        print(text)
        lines.append(text)

    info = machine_info()
    say(
        f"machine: {info['cpu']}; {info['usable_cores']} usable of {info['logical_cores']} logical cores; "
        f"tracer threads {info['tracer_threads']}"
    )
    say(
        f"python {info['python']} on {info['platform']}; numpy {info['numpy']}, scipy {info['scipy']}, "
        f"embreex {info['embreex']}, trimesh {info['trimesh']}"
    )
    if args.profile:
        print(profile_form_factors(args.profile, args.rays_per_patch))
        return 0

    sizes = [1000] if args.quick else (args.sizes or list(SIZES))
    reuse_size = args.reuse_size or (1000 if args.quick else 20000)
    raw_cap = 1 << 20 if args.quick else RAW_MAX_RAYS

    def reps(n: int) -> int:
        return args.repeats or (3 if args.quick else REPEATS[n])

    say(
        f"scene: furnished office 9 × 8 × 3 m, 9 desks, 12 ceiling panels{'; QUICK mode' if args.quick else ''}"
    )
    load_before = os.getloadavg()
    results = []
    for n in sizes:
        print(f"… {n} patches (patch_size_m = {SIZES[n]}, {reps(n)} runs)", file=sys.stderr, flush=True)
        results.append(in_child(size_case, SIZES[n], reps(n), args.rays_per_patch, raw_cap))
    print(f"reuse: {reuse_size} patches", file=sys.stderr, flush=True)
    reuse = in_child(reuse_case, SIZES[reuse_size], reps(reuse_size), args.rays_per_patch)

    load_after = os.getloadavg()
    say(
        f"load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in load_before)}; "
        f"after: {', '.join(f'{x:.2f}' for x in load_after)}"
        + (
            "  — WARNING: the machine was busy before the start; times are pessimistic"
            if load_before[0] > 0.5
            else ""
        )
    )
    say()
    say(
        "Table 1 — per patch count, each in a fresh child process. ff [s], ff rays/s, solve, e2e: medians "
        "of 'runs' simulate() calls. Paired: up to "
        f"{RAW_REPEATS} times, the stage's own rays (precomputed, untimed) traced raw, then "
        "hemisphere_form_factors on the same tracer; ratio = median over pairs of paired ff rays/s ÷ the "
        f"better raw rays/s, target ≥ {RATIO_TARGET}. Δ RSS = peak − RSS after imports and scene validation."
    )
    say(size_table(results))
    for r in results:
        if r["runs"] < 3:
            say(f"  note: {r['patches']} patches: {r['runs']} run(s) only (each is long); median of those")
    say()
    say(
        "Table 1b — median seconds per simulate() stage; the paired run's sample, pairs, cores kept busy, nnz"
    )
    say(stage_table(results))
    say()
    say("Targets")
    say("\n".join(targets(results)))
    say()
    say(
        f"Table 2 — geometry reuse at {reuse['patches']} patches, one in-memory GeometryCache "
        f"(medians of {reuse['runs']} repetitions, each with a fresh cache)"
    )
    say(reuse_table(reuse))
    if not args.quick:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("```\n" + "\n".join(lines) + "\n```\n", encoding="utf-8")
    if args.json:
        args.json.write_text(
            json.dumps(
                {"machine": info, "load": [load_before, load_after], "sizes": results, "reuse": reuse},
                indent=2,
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
