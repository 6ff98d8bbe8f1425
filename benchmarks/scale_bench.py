"""Scale benchmark (issue 13, "Large scenes"): an open-plan floor at about 10k, 50k, 100k and
200k patches, end to end at the 'standard' rays, with stage times, peak memory and the
form-factor stage's throughput against raw Embree.

    python benchmarks/scale_bench.py            # all sizes (long: the 200k size alone takes minutes)
    python benchmarks/scale_bench.py --quick    # a smoke run: the 10k size, one run
    python benchmarks/scale_bench.py --sizes 10000 50000

The floor is 30 × 20 × 3 m with 6 × 4 ceiling panels in 4 switching zones (4 luminaire
groups: 4 solves in one block of Jacobi sweeps) and a 6 × 4 grid of desks; only the patch
size changes between sizes (a uniform mesh). Each size runs in a fresh child process
(multiprocessing "spawn"), so its peak RSS is its own high-water mark. In the child:
``simulate()`` runs ``runs`` times (medians of the stage times), then the paired ratio
(``paired_row_blocks``): the patches in 4 row blocks, and for each block, in alternating
order, the form-factor stage on those rows (``hemisphere_form_factors(rows=)``, its setup
included) and raw Embree on the very rays the stage traces for them
(``engine.formfactors.hemisphere_ray_maker``, generated untimed 2^22 rays at a time, traced
in the same order in CHUNK_RAYS chunks of ``intersect_serial`` on the tracer's threads),
all on one tracer: ratio = the stage's rays/s ÷ raw rays/s over all blocks (target ≥ 0.8
at every size). Every ray of the stage is traced raw, in short alternations, so a load that
drifts during the run touches both sides alike; the CPU ratio (raw CPU-s per ray ÷ the
stage's) is printed too: it does not depend on the load. ``--profile N`` prints where the
stage's CPU time goes at N patches (cProfile on one thread). The machine's load average is
printed: on a shared machine the times are pessimistic and the tables are to be re-run on
an idle one.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import statistics
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.engine_bench import (  # noqa: E402
    MIB,
    STAGES,
    bvh_build_s,
    format_table,
    in_child,
    load_line,
    machine_info,
    peak_rss_mib,
    timed,
)
from engine.formfactors import hemisphere_form_factors, hemisphere_ray_maker  # noqa: E402
from engine.patches import build_patches  # noqa: E402
from engine.pipeline import simulate  # noqa: E402
from engine.rays import CHUNK_RAYS, RayTracer  # noqa: E402
from engine.rooms import desk_surfaces, office  # noqa: E402
from engine.scene import Scene  # noqa: E402

WIDTH_M, DEPTH_M, HEIGHT_M = 30.0, 20.0, 3.0
PANELS = (6, 4)
DESKS = (6, 4)
# target patch count -> patch_size_m giving about that many patches (measured; the actual
# counts are printed)
SIZES = {10000: 0.41, 50000: 0.182, 100000: 0.128, 200000: 0.0905}
RUNS = {10000: 3, 50000: 2, 100000: 1, 200000: 1}
RATIO_TARGET = 0.8
E2E_TARGET = (100000, 30.0, 2048.0)  # patches, seconds, MiB
RAW_SUB_RAYS = 1 << 22  # raw rays generated (untimed) and then traced at a time
ROW_BLOCKS = 4
RESULTS = ROOT / "benchmarks" / "results" / "scale_bench.md"


def open_plan_floor(patch_size_m: float) -> dict:
    """The 30 × 20 × 3 m open-plan floor (``engine.rooms.office`` plus desks), panels in
    4 zones (quadrants of the floor), as a scene document (dict)."""
    doc = office(
        width_m=WIDTH_M, depth_m=DEPTH_M, height_m=HEIGHT_M, panels=PANELS, desks=0, patch_size_m=patch_size_m
    )
    doc["name"] = "open-plan floor (scale benchmark)"
    for lum in doc["luminaires"]:
        x_m, y_m = lum["center"][0], lum["center"][1]
        lum["group"] = f"zone {'W' if x_m < WIDTH_M / 2 else 'E'}{'S' if y_m < DEPTH_M / 2 else 'N'}"
    nx, ny = DESKS
    for i in range(nx):
        for j in range(ny):
            x_m = WIDTH_M * (i + 0.5) / nx - 0.8
            y_m = DEPTH_M * (j + 0.5) / ny - 0.4
            doc["surfaces"] += desk_surfaces(f"desk {i + 1}-{j + 1}", x_m, y_m)
    doc["sensors"] = doc["sensors"][:1]  # the workplane grid
    return doc


def rss_mib() -> float:
    """This process's resident set now [MiB] (Linux /proc/self/statm)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / MIB


def peak_during(fn, every_s: float = 0.005) -> tuple[float, object]:
    """(highest resident set while ``fn()`` ran [MiB], its result), sampled by a thread."""
    peak, done = [rss_mib()], threading.Event()

    def sample() -> None:
        while not done.wait(every_s):
            peak[0] = max(peak[0], rss_mib())

    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    try:
        out = fn()
    finally:
        done.set()
        watcher.join()
    return max(peak[0], rss_mib()), out


def paired_row_blocks(patches, rays_per_patch: int, seed: int, passes: int, blocks: int = ROW_BLOCKS) -> dict:
    """The form-factor stage and raw Embree on the same rays, alternating row block by row
    block, on one tracer (see the module doc). Raw traces each sub-block twice: in the
    stage's (coherent) order and in the rays' own Sobol' order, as a caller that knew
    nothing of the order would; the ratio is against the faster. Returns totals over all
    blocks and passes, and the stage's highest resident set above its start per ray."""
    n, r = patches.n_patches, int(rays_per_patch)
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    make_rays, order = hemisphere_ray_maker(patches, r, seed)
    back = np.argsort(order)
    tracer.intersect_serial(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))  # commit the BVH
    cuts = np.linspace(0, n, blocks + 1).astype(int)
    sub = max(1, RAW_SUB_RAYS // r)
    tot = {"raw_s": 0.0, "raw_cpu_s": 0.0, "raw_sobol_s": 0.0, "ff_s": 0.0, "ff_cpu_s": 0.0, "rays": 0}
    nnz, ff_bytes_per_ray = 0, 0.0

    def trace(o: np.ndarray, d: np.ndarray) -> tuple[float, float]:
        def chunk(x: int, y: int) -> None:
            tracer.intersect_serial(o[x:y], d[x:y])

        wall, cpu, _ = timed(lambda: tracer.map_chunks(chunk, len(o), CHUNK_RAYS))
        return wall, cpu

    def raw(a: int, b: int) -> None:
        for s0 in range(a, b, sub):
            k = min(s0 + sub, b) - s0
            o, d = make_rays(np.arange(s0, s0 + k))
            wall, cpu = trace(o, d)
            tot["raw_s"] += wall
            tot["raw_cpu_s"] += cpu
            o, d = (x.reshape(k, r, 3)[:, back].reshape(-1, 3) for x in (o, d))  # Sobol' order
            tot["raw_sobol_s"] += trace(o, d)[0]

    def stage(a: int, b: int) -> None:
        nonlocal nnz, ff_bytes_per_ray
        start = rss_mib()
        peak, (wall, cpu, ff) = peak_during(
            lambda: timed(lambda: hemisphere_form_factors(patches, tracer, r, seed, rows=slice(a, b)))
        )
        tot["ff_s"] += wall
        tot["ff_cpu_s"] += cpu
        nnz += ff.matrix.nnz
        ff_bytes_per_ray = max(ff_bytes_per_ray, (peak - start) * MIB / ((b - a) * r))

    for p in range(passes):
        for k in range(blocks):
            a, b = int(cuts[k]), int(cuts[k + 1])
            for step in (raw, stage) if (p * blocks + k) % 2 == 0 else (stage, raw):
                step(a, b)
            tot["rays"] += (b - a) * r
    raw_rate = tot["rays"] / min(tot["raw_s"], tot["raw_sobol_s"])
    ff_rate = tot["rays"] / tot["ff_s"]
    return {
        **tot,
        "raw_rays_per_s": raw_rate,
        "raw_coherent_rays_per_s": tot["rays"] / tot["raw_s"],
        "raw_sobol_rays_per_s": tot["rays"] / tot["raw_sobol_s"],
        "ff_rays_per_s": ff_rate,
        "ratio": ff_rate / raw_rate,
        "cpu_ratio": tot["raw_cpu_s"] / tot["ff_cpu_s"],
        "raw_cores_busy": tot["raw_cpu_s"] / tot["raw_s"],
        "ff_cores_busy": tot["ff_cpu_s"] / tot["ff_s"],
        "ff_bytes_per_ray": ff_bytes_per_ray,
        "passes": passes,
        "blocks": blocks,
        "ff_nnz": nnz // passes,
    }


def size_case(patch_size_m: float, runs: int, passes: int) -> dict:
    """One size in this (child) process: simulate() ``runs`` times, then the paired ratio."""
    scene = Scene.model_validate(open_plan_floor(patch_size_m))
    base = peak_rss_mib()
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        sol = simulate(scene)
        e2e = time.perf_counter() - t
        stages = dict(sol.document["timings_s"])
        stages["other"] = stages["total"] - sum(stages.get(k, 0.0) for k in STAGES)
        stages["end_to_end"] = e2e
        times.append(stages)
        patches, counts, iterations = sol.patches, sol.document["counts"], sol.solve.iterations
        del sol
    peak = peak_rss_mib()
    settings = scene.settings.resolved()
    paired = paired_row_blocks(patches, settings.rays_per_patch, settings.seed, passes)
    return {
        "patches": counts["patches"],
        "rays_per_patch": settings.rays_per_patch,
        "form_factor_rays": counts["form_factor_rays"],
        "iterations": iterations,
        "runs": runs,
        "median_s": {k: statistics.median(t[k] for t in times) for k in times[0]},
        "bvh_build_s": bvh_build_s(patches),
        "paired": paired,
        "base_rss_mib": base,
        "peak_rss_mib": peak,
    }


def profile_stage(target_patches: int, top: int = 14) -> str:
    """Where the form-factor stage's CPU time goes at about ``target_patches`` patches:
    cProfile (timer: this thread's CPU time, so other processes' load does not count) of
    the stage on a one-thread tracer, where every step of the stage runs on this thread."""
    scene = Scene.model_validate(open_plan_floor(SIZES[target_patches]))
    settings = scene.settings.resolved()
    patches = build_patches(scene, settings.patch_size_m)
    tracer = RayTracer(patches.vertices_m, patches.triangles, threads=1)
    r, seed = settings.rays_per_patch, settings.seed
    hemisphere_form_factors(patches, tracer, r, seed, rows=slice(0, 64))  # commit the BVH, load the kernels
    prof = cProfile.Profile(time.thread_time)
    prof.enable()
    hemisphere_form_factors(patches, tracer, r, seed)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    head = f"form-factor stage profile (thread CPU time, 1 thread): {patches.n_patches} patches × {r} rays"
    return head + "\n" + buf.getvalue()


def tables(results: list[dict]) -> list[str]:
    head = ["patches", "runs", "ff rays", *(f"{s} [s]" for s in STAGES), "other [s]", "e2e [s]"]
    head += [
        "ff rays/s",
        "paired ff rays/s",
        "raw coherent",
        "raw Sobol'",
        "ratio",
        "CPU ratio",
        "ff B/ray",
        "iters",
        "peak RSS [MiB]",
        "B/(patch·ray)",
    ]
    rows = []
    for r in results:
        m, p = r["median_s"], r["paired"]
        delta = (r["peak_rss_mib"] - r["base_rss_mib"]) * MIB
        rows.append(
            [
                str(r["patches"]),
                str(r["runs"]),
                f"{r['form_factor_rays'] / 1e6:.1f}M",
                *(f"{m.get(s, float('nan')):.2f}" for s in STAGES),
                f"{m['other']:.2f}",
                f"{m['end_to_end']:.2f}",
                f"{r['form_factor_rays'] / m['form_factors'] / 1e6:.2f}M",
                f"{p['ff_rays_per_s'] / 1e6:.2f}M",
                f"{p['raw_coherent_rays_per_s'] / 1e6:.2f}M",
                f"{p['raw_sobol_rays_per_s'] / 1e6:.2f}M",
                f"{p['ratio']:.2f}",
                f"{p['cpu_ratio']:.2f}",
                f"{p['ff_bytes_per_ray']:.1f}",
                str(r["iterations"]),
                f"{r['peak_rss_mib']:.0f}",
                f"{delta / r['form_factor_rays']:.1f}",
            ]
        )
    lines = [format_table(head, rows), "", "Targets"]
    for r in results:
        ok = "met" if r["paired"]["ratio"] >= RATIO_TARGET else "NOT met"
        lines.append(
            f"  form factors ≥ {RATIO_TARGET} × raw Embree at {r['patches']} patches: {r['paired']['ratio']:.2f} — {ok}"
        )
    n, secs, mib = E2E_TARGET
    for r in results:
        if abs(r["patches"] - n) < 0.2 * n:
            e2e, peak = r["median_s"]["end_to_end"], r["peak_rss_mib"]
            lines.append(
                f"  {r['patches']} patches end to end < {secs:.0f} s: {e2e:.1f} s — {'met' if e2e < secs else 'NOT met'}; "
                f"peak < {mib / 1024:.0f} GiB: {peak:.0f} MiB — {'met' if peak < mib else 'NOT met'}"
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: the 10k size, one run, no file written")
    ap.add_argument("--sizes", type=int, nargs="+", choices=sorted(SIZES), help="target patch counts")
    ap.add_argument("--out", type=Path, default=RESULTS, help="write the table here")
    ap.add_argument(
        "--profile", type=int, choices=sorted(SIZES), help="print the stage's CPU profile at this size"
    )
    args = ap.parse_args(argv)
    if args.profile:
        print(in_child(profile_stage, args.profile))
        return 0
    sizes = [10000] if args.quick else (args.sizes or list(SIZES))
    info = machine_info()
    lines = [
        f"machine: {info['cpu']}; {info['usable_cores']} usable of {info['logical_cores']} logical cores; "
        f"tracer threads {info['tracer_threads']}; numpy {info['numpy']}, scipy {info['scipy']}, "
        f"embreex {info['embreex']}",
        f"scene: open-plan floor {WIDTH_M:g} × {DEPTH_M:g} × {HEIGHT_M:g} m, {PANELS[0] * PANELS[1]} panels "
        f"in 4 groups, {DESKS[0] * DESKS[1]} desks; 'standard' rays; uniform mesh"
        + ("; QUICK mode" if args.quick else ""),
    ]
    before = os.getloadavg()
    results = []
    for n in sizes:
        runs = 1 if args.quick else RUNS[n]
        print(f"… {n} patches (patch_size_m = {SIZES[n]}, {runs} run(s))", file=sys.stderr, flush=True)
        results.append(in_child(size_case, SIZES[n], runs, 1 if args.quick or n >= 100000 else 2))
    after = os.getloadavg()
    lines.append(load_line(before, after))
    lines += [
        "",
        "Stage times: medians over 'runs' simulate() calls (timings_s of the result document). Paired: "
        f"{ROW_BLOCKS} row blocks, each traced raw (the stage's own rays, same order) and by the stage, "
        "alternating, on one tracer; raw rays/s with the rays in the stage's coherent order and in their "
        "Sobol' order; ratio = stage rays/s ÷ the faster raw rays/s over all of them; CPU ratio = raw "
        "(coherent) CPU-s ÷ stage CPU-s for the same rays (load-independent); ff B/ray = the stage's highest "
        "resident set above its start ÷ its rays (largest row block; the matrix is ≤ 12 B per ray). "
        "B/(patch·ray) = (peak − RSS after scene validation) ÷ form-factor rays.",
        *tables(results),
    ]
    print("\n".join(lines))
    if not args.quick:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("```\n" + "\n".join(lines) + "\n```\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
