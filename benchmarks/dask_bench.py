"""The Dask executor against the local one (issue 12; prints tables, never asserts times).

    python benchmarks/dask_bench.py [--quick] [--repeats 3] [--variants 20] [--rays N] [--no-pin]
        [--cache tmpfs|disk] [--parts small,office,build,alone]

1. **Two studies** of ``--variants`` wall reflectances, one geometry each: the small
   example room (draft, seed 0: 25-33 ms items, the fixed per-item cost) and
   examples/sidelit_office.json at its own default quality (a realistic item: about
   1.7 s of CPU, pictures included); on the local executor (one worker process) and on
   Dask with one and two workers (the items grouped into tasks by their estimated cost,
   service.batches.consecutive_tasks; the office's 3,100 patches are one geometry task,
   as the local worker builds them inside its job). Wall time: the job record's,
   submission to end (the client polls every ``POLL_S``); service and cluster started,
   and every worker (the local one by a warm-up job, each Dask worker by that job and
   ``warm_worker``) warmed by a solve of ``warm_scene`` with its files, pictures
   included; median of ``--repeats``, each on a fresh data directory and a fresh shared
   cache (``--cache``: tmpfs by default, or the disk). The Dask rows split the wall time
   into the item tasks' own time on their workers (/metrics'
   ``heliodon_dask_task_duration_seconds_sum``) and the rest (scheduling, transfers, the
   geometry task, the service's own work); every row has the CPU time the worker
   processes used during the study (all of them, and the busiest): on a loaded machine,
   where wall time shows contention, CPU time still shows the work.
2. **A 50k-patch form-factor build** (``benchmarks/engine_bench.py``'s furnished office at
   ``patch_size_m`` 0.076, its own rays per patch unless ``--rays``): the geometry artefact
   built in one process (what the local executor's worker does; it writes no file), and
   on Dask as a job submits it (``DaskSlot.geometry_tasks``: one geometry task on one
   worker, six row blocks on two; also three blocks on one worker), from submission to
   the artefact in the shared cache, the cache on tmpfs and on the disk; with each
   task's compute time from Dask's task stream and each worker's CPU time; what a new
   file costs on the disk and on tmpfs here (``fresh_writes``: this VM backs fresh
   memory on first touch); and one row block's rays outside Dask (each half alone, all
   rows alone, both halves at once), wall and CPU.

**One core per worker.** Every worker process (the local executor's and each Dask
worker) is pinned to its own CPU (``os.sched_setaffinity``), so a worker is one core, as
on a cluster of one-core workers, and two workers on this 2-core machine are two cores;
unpinned, one worker's ray tracer would already use both cores (``--no-pin`` leaves them
so: on a heavily loaded machine a pinned worker cannot move to a free core).

``--quick`` (1 run, 10 variants, 5 of the office, 128 rays per patch for the 50k build)
is for a loaded machine; the full run (20 variants of each study, 3 runs of the small
one, 1 of the office; about 7 minutes idle) is for an idle one. Written to benchmarks/results/dask.md with the
load average before and after: figures from a shared, loaded machine must be re-run on an
idle one before they are quoted.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

KEY = "bench-key-0123456789"
AUTH = {"Authorization": f"Bearer {KEY}"}
RESULTS = Path(__file__).resolve().parent / "results" / "dask.md"
CACHE_ROOTS = {"tmpfs": "/dev/shm" if Path("/dev/shm").is_dir() else None, "disk": None}
"""Where the shared geometry cache of a run lives: tmpfs (a one-host cluster's cache in
memory, ``HELIODON_CACHE_DIR=/dev/shm/...``) or the disk (the system's temporary directory)."""
CACHE = "tmpfs"
"""The cache of the studies and of the builds' main rows (``--cache``)."""
FF_PATCH_SIZE_M = 0.076
"""benchmarks/engine_bench.py's patch size for about 50k patches in the furnished office."""


# ------------------------------------------------------------------ pinning


def pin_process(pid: int, cpus: set[int]) -> None:
    """Pin every thread of process ``pid`` (threads started later inherit it) to ``cpus``."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            os.sched_setaffinity(int(tid), cpus)
        except ProcessLookupError:  # a thread that just ended
            pass


def pin_self(cpus: set[int]) -> None:
    """Run on a Dask worker: pin that worker process to ``cpus``."""
    pin_process(os.getpid(), cpus)


def pin_workers(client) -> dict[str, int]:
    """Each Dask worker of ``client``'s cluster on its own CPU: address -> CPU."""
    cpus = sorted(os.sched_getaffinity(0))
    placed = {addr: cpus[k % len(cpus)] for k, addr in enumerate(sorted(client.scheduler_info()["workers"]))}
    for addr, cpu in placed.items():
        client.run(pin_self, {cpu}, workers=[addr])
    return placed


# ------------------------------------------------------------------ the study


OFFICE = Path(__file__).resolve().parents[1] / "examples" / "sidelit_office.json"
STUDIES = {
    "small": "the small example room at draft (33 ms items: the fixed per-item cost)",
    "office": "examples/sidelit_office.json at its default quality (standard, 3,100 patches)",
}


def study(n: int, which: str = "small") -> dict:
    """``n`` wall-reflectance variants of one geometry: the small example room at draft, or
    the sidelit office example at its own (default) quality."""
    import json

    from service.examples import small_room

    if which == "office":
        base = json.loads(OFFICE.read_text(encoding="utf-8"))
    else:
        base = small_room(settings={"seed": 0, "quality": "draft"})
    return {
        "base": base,
        "variants": [
            {"name": f"v{k:02d}", "materials": {"wall": {"reflectance": 0.1 + 0.6 * k / max(1, n - 1)}}}
            for k in range(n)
        ],
    }


def warm_scene(which: str = "office") -> dict:
    """A scene of another geometry (seed) than study ``which``'s that takes its code paths:
    the office example at draft and seed 99 (its pictures are the study's: the same
    views, styles and map, so a worker that solved it has imported VTK, made its EGL
    window and drawn every kind of picture), or the small room at seed 99 (which, like
    its study, writes no pictures). Its geometry leaves no cache entry the study could
    use. (A worker warmed by the small room paid 1.5-2.5 s of CPU more on its first
    office item, measured, once per worker: two workers paid it twice, in parallel.)"""
    import json

    from service.examples import small_room

    if which != "office":
        return small_room(settings={"seed": 99, "quality": "draft"})
    doc = json.loads(OFFICE.read_text(encoding="utf-8"))
    return doc | {"settings": {**doc.get("settings", {}), "seed": 99, "quality": "draft"}}


def warm_worker() -> None:
    """Run on every Dask worker before timing (what the local run's warm-up job does for
    its one worker): a solve of ``warm_scene()`` (the office) and its files, pictures
    included, so that no worker imports VTK or starts its renderer inside a timed study
    (without this only the worker that ran the warm-up job was warm)."""
    from engine.pipeline import simulate
    from engine.scene import load_scene
    from service.artifacts import write_artifacts

    with tempfile.TemporaryDirectory() as out:
        write_artifacts(simulate(load_scene(warm_scene())), Path(out))


POLL_S = 0.25
"""Between two looks at the job [s]. The wall time is the job record's own (submission to
end), so the polling does not set it; polling every 10 ms cost this process 35 % of a
CPU (7 ms per GET, measured at load 4), taken from a pinned worker when two workers
occupy both CPUs."""


def finish(c, body: dict) -> float:
    """Submit a job, wait for it; its wall time [s] from the record: submission to end."""
    import datetime as dt

    job = c.post("/v1/jobs", json=body, headers=AUTH).json()
    while True:
        state = c.get(f"/v1/jobs/{job['id']}", headers=AUTH).json()
        if state["state"] in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(POLL_S)
    if state["state"] != "succeeded":
        raise SystemExit(f"job {state['state']}: {state.get('error')}")
    ends = [dt.datetime.fromisoformat(state[k].replace("Z", "+00:00")) for k in ("created_at", "finished_at")]
    return (ends[1] - ends[0]).total_seconds()


def task_seconds(c) -> float:
    """Sum of the item tasks' own durations on the workers so far [s] (/metrics)."""
    text = c.get("/metrics", headers=AUTH).text
    m = re.search(r"^heliodon_dask_task_duration_seconds_sum ([0-9.e+-]+)$", text, re.M)
    return float(m.group(1)) if m else 0.0


def proc_cpu_seconds(pid: int) -> float:
    """CPU time [s] process ``pid`` has used so far, every thread (/proc/<pid>/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def workers_cpu(settings, jobs: list) -> dict:
    """CPU time [s] of every worker process so far: the local executor's job workers
    (``jobs``: their PIDs) or each Dask worker's."""
    if settings.executor != "dask":
        return {pid: proc_cpu_seconds(pid) for pid in jobs}
    import distributed

    with distributed.Client(settings.dask_address, set_as_default=False) as cl:
        return cl.run(cpu_seconds)


def run_study(
    settings_kw: dict, body: dict, pin: bool, which: str = "office"
) -> tuple[float, float, float, float, float]:
    """(wall time [s] of one study (its job record: submission to end), its item tasks' own
    time on Dask workers [s], its geometry tasks' compute time [s] (Dask's task stream),
    the CPU time [s] the worker processes used during it, all of them and the busiest)."""
    from fastapi.testclient import TestClient

    from service.core.config import ServiceSettings
    from service.main import create_app

    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory(dir=CACHE_ROOTS[CACHE]) as cache:
        settings = ServiceSettings(data_dir=Path(tmp), api_keys=KEY, cache_dir=Path(cache), **settings_kw)
        with TestClient(create_app(settings)) as c:
            jobs = [p.pid for p in multiprocessing.active_children() if "job" in p.name]
            if pin and settings.executor == "local":  # the job worker processes: one core each
                for k, pid in enumerate(jobs):
                    pin_process(pid, {sorted(os.sched_getaffinity(0))[k % os.cpu_count()]})
            finish(c, {"scene": warm_scene(which)})  # worker imports, kernels, renderer: untimed
            before, start, cpu0 = task_seconds(c), time.time(), workers_cpu(settings, jobs)
            wall = finish(c, body)
            inside, cpu1 = task_seconds(c) - before, workers_cpu(settings, jobs)
    used = [cpu1[w] - cpu0[w] for w in cpu1]
    return wall, inside, geometry_seconds(settings, start), sum(used), max(used)


def geometry_seconds(settings, start: float) -> float:
    """Elapsed time [s] of the geometry tasks (patches, row blocks, geometry) that ran since
    ``start``, first start to last stop, from Dask's task stream (0 when local)."""
    import distributed

    if settings.executor != "dask":
        return 0.0
    with distributed.Client(settings.dask_address, set_as_default=False) as cl:
        stream = cl.get_task_stream(start=start)
    spans = [
        (ss["start"], ss["stop"])
        for rec in stream
        if str(rec["key"]).startswith(("heliodon-geometry-", "heliodon-patches-", "heliodon-block-"))
        for ss in rec["startstops"]
        if ss["action"] == "compute"
    ]
    return max(b for _, b in spans) - min(a for a, _ in spans) if spans else 0.0


# ------------------------------------------------------------------ the 50k build


def ff_scene(rays: int | None) -> dict:
    from benchmarks.engine_bench import furnished_office

    return furnished_office(FF_PATCH_SIZE_M, rays)


def build_local(doc: dict, pin: bool) -> tuple[float, dict]:
    """Wall time [s] of build_geometry in this process pinned to one CPU, and its stages."""
    from engine.pipeline import build_geometry
    from engine.scene import Scene
    from service.worker import steady_malloc

    steady_malloc()  # as the local executor's worker does at its start
    everything = os.sched_getaffinity(0)
    if pin:
        pin_process(os.getpid(), {min(everything)})
    try:
        scene = Scene.model_validate(doc)
        t = time.perf_counter()
        art = build_geometry(scene, scene.settings.resolved())
        wall = time.perf_counter() - t
    finally:
        if pin:
            pin_process(os.getpid(), everything)
    return wall, {"patches": art.patches.n_patches, "nnz": art.form_factors.matrix.nnz, **art.build_seconds}


def build_on_dask(address: str, doc: dict, blocks: int, cache_root: str | None) -> tuple[float, dict]:
    """Wall time [s] from submitting the scene's geometry tasks (``blocks`` row blocks, 0:
    the executor's automatic choice, -1: one geometry task) to the artefact in the shared
    cache (a fresh directory under ``cache_root``); compute seconds per task kind."""
    from engine.cache import geometry_key
    from engine.scene import Scene
    from service.core.config import ServiceSettings
    from service.executors.dask import RUN_FILE, DaskExecutor
    from service.metrics import ServiceMetrics

    with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory(dir=cache_root) as cache:
        settings = ServiceSettings(
            data_dir=Path(tmp),
            api_keys=KEY,
            executor="dask",
            dask_address=address,
            cache_dir=Path(cache),
            dask_split_patches=1 if blocks >= 0 else 10**12,
            dask_form_factor_blocks=max(0, blocks),
        )
        ex = DaskExecutor(settings, ServiceMetrics())
        slot = ex.slots(1)[0]
        try:
            job_dir = Path(tmp) / "job"
            job_dir.mkdir()
            (job_dir / RUN_FILE).write_text("bench")
            scene = Scene.model_validate(doc)
            ex.client.get_task_stream(start=time.time())  # the scheduler records from now on
            start = time.time()
            t = time.perf_counter()
            futures = slot.geometry_tasks(
                doc, scene, geometry_key(scene, scene.settings.resolved()), {"limits": None}, job_dir, "bench"
            )
            answer = futures[-1].result()
            wall = time.perf_counter() - t
            if not answer.get("built"):
                raise SystemExit(f"geometry not built: {answer}")
            stream = ex.client.get_task_stream(start=start)
            for f in futures:
                f.release()
        finally:
            slot.close()
    parts: dict[str, float] = {}
    for rec in stream:
        kind = str(rec["key"]).split("-")[1]
        for ss in rec["startstops"]:
            name = kind if ss["action"] == "compute" else ss["action"]
            parts[name] = max(parts.get(name, 0.0), ss["stop"] - ss["start"])  # the longest of each kind
    return wall, parts | {f"{k} (CPU)": v[1] for k, v in answer.get("stages", {}).items()}


# ------------------------------------------------------------------ CPU and threads


def cpu_seconds() -> float:
    """This process's CPU time so far [s] (run on a Dask worker: that worker's)."""
    return time.process_time()


def thread_limits() -> dict:
    """What bounds this process's threads: its CPUs, the BLAS/OpenMP variables, the ray
    tracer's threads (engine.rays.default_threads) and numba's."""
    import numba

    from engine.rays import default_threads

    env = {
        k: os.environ.get(k, "unset") for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    }
    return env | {
        "cpus": sorted(os.sched_getaffinity(0)),
        "ray threads": default_threads(),
        "numba threads": numba.get_num_threads(),
    }


def block_alone(doc: dict, part: str, cpu: int | None) -> tuple[float, float]:
    """(wall [s], CPU [s]) of one row block's rays (engine.pipeline.form_factor_rows) in this
    process pinned to ``cpu``: rows ``part`` 'first half' | 'second half' | 'all'; the
    patches built before, untimed."""
    from engine.pipeline import form_factor_rows, geometry_patches
    from engine.scene import Scene
    from service.worker import steady_malloc

    steady_malloc()  # as a worker does
    if cpu is not None:
        pin_process(os.getpid(), {cpu})
    scene = Scene.model_validate(doc)
    settings = scene.settings.resolved()
    patches, _ = geometry_patches(scene, settings)
    n = patches.n_patches
    rows = {"first half": slice(0, n // 2), "second half": slice(n // 2, n), "all": slice(0, n)}[part]
    t, c = time.perf_counter(), time.process_time()
    form_factor_rows(scene, settings, patches, rows)
    return time.perf_counter() - t, time.process_time() - c


def blocks_alone(doc: dict, pin: bool) -> list[tuple[str, float, float]]:
    """Row blocks traced outside Dask, each in a fresh process pinned to one CPU: each half
    alone, all rows alone, then both halves at once on two CPUs."""
    from concurrent.futures import ProcessPoolExecutor

    cpus = sorted(os.sched_getaffinity(0))
    ctx = multiprocessing.get_context("spawn")
    out = []
    for part in ("first half", "second half", "all"):
        with ProcessPoolExecutor(1, mp_context=ctx) as pool:
            wall, cpu = pool.submit(block_alone, doc, part, cpus[0] if pin else None).result()
        out.append((f"{part}, alone", wall, cpu))
    with ProcessPoolExecutor(2, mp_context=ctx) as pool:
        both = [
            pool.submit(block_alone, doc, part, cpus[k % len(cpus)] if pin else None)
            for k, part in enumerate(("first half", "second half"))
        ]
        for part, f in zip(("first half", "second half"), both, strict=True):
            wall, cpu = f.result()
            out.append((f"{part}, both halves at once", wall, cpu))
    return out


# ------------------------------------------------------------------ the report's tables


FRESH_WRITE_MB = 256
"""Size of the file ``fresh_writes`` writes [MB]."""


def fresh_writes(mb: int = FRESH_WRITE_MB) -> list[tuple[str, float, float]]:
    """(where, wall [s], CPU [s]) of writing a new ``mb`` MB file to the disk (the system's
    temporary directory) and to tmpfs (/dev/shm), then deleting it: what the shared
    cache's files cost on this machine. On this VM (a Firecracker guest) memory the host
    has not backed yet costs a host-side fault on first touch, so a new file's page cache
    costs far more CPU on some runs than on others (the host takes freed pages back after
    a while)."""
    block = os.urandom(2**20)
    out = []
    for where, root in (("disk", None), ("tmpfs", CACHE_ROOTS["tmpfs"])):
        if where == "tmpfs" and root is None:
            continue
        with tempfile.NamedTemporaryFile(dir=root) as fh:
            t, c = time.perf_counter(), time.process_time()
            for _ in range(mb):
                fh.write(block)
            fh.flush()
            out.append((where, time.perf_counter() - t, time.process_time() - c))
    return out


def build_lines(doc: dict, info: dict, builds: list, writes: list) -> list[str]:
    """The 50k build's table and ratios (builds: the one-process row, then Dask's; info:
    the one-process build's patches and non-zeros)."""
    base = builds[0][1]
    by = {name: (t, cpu) for name, t, _, cpu in builds}

    def find(n: int, cache: str, split: bool) -> tuple[float, dict] | None:
        for name, value in by.items():
            if name.startswith(f"Dask, {n} worker(s)") and name.endswith(f"cache on {cache}"):
                if ("row block" in name) == split:
                    return value
        return None

    lines = [
        f"## A {info['patches']}-patch form-factor build "
        f"({doc['settings'].get('rays_per_patch', 'default')} rays per patch, {info['nnz']:,} non-zeros)",
        "",
        "Wall: submission to the artefact in the shared cache (Dask) or build_geometry's call "
        "(one process: the local executor's worker keeps the artefact in memory and writes no "
        "file). Task compute [s]: the longest task of each kind from Dask's task stream "
        "(patches: the patch build; block: one row block's rays; geometry: the assembly, the "
        "sensor rays and the write; transfer: the longest copy of a block). CPU [s]: the CPU "
        "time each worker process used during the build. One worker: one geometry task (the "
        "executor's choice: row blocks there would only queue; three blocks measured 25.7 s "
        "against 24.1 s for one task in the run before this choice, disk cache).",
        "",
        "| where | wall [s] | vs one process | task compute [s] | CPU per worker [s] |",
        "|---|---:|---:|---|---|",
        *[
            f"| {name} | {t:.1f} | {t / base:.2f} × | "
            + ", ".join(f"{k} {v:.1f}" for k, v in parts.items() if isinstance(v, float))
            + " | "
            + (", ".join(f"{v:.1f}" for v in cpu.values()) or "—")
            + " |"
            for name, t, parts, cpu in builds
        ],
        "",
    ]
    for cache in ("tmpfs", "disk"):
        one, two = find(1, cache, False), find(2, cache, True)
        if one is None or two is None:
            continue
        lines += [
            f"Cache on {cache}: Dask's overhead at one worker {100 * (one[0] / base - 1):+.0f} % "
            f"(target < 10 %); speed-up from one worker to two {one[0] / two[0]:.2f} × "
            f"(target ≥ 1.7 ×); in CPU time, one worker against the busier of two: "
            f"{sum(one[1].values()) / max(two[1].values()):.2f} ×.",
            "",
        ]
    if writes:
        lines += [
            f"Writing a new {FRESH_WRITE_MB} MB file on this machine (the cost behind the cache's "
            "files; this VM backs fresh guest memory on first touch, so it varies run to run): "
            + "; ".join(f"{where} {wall:.2f} s wall, {cpu:.2f} s CPU" for where, wall, cpu in writes)
            + ". A split build writes its blocks (12 B per non-zero) and the artefact once; "
            "the one-geometry-task build writes the whole artefact.",
            "",
        ]
    return lines


def alone_lines(alone: list) -> list[str]:
    return [
        "### One row block's rays outside Dask (engine.pipeline.form_factor_rows)",
        "",
        "Each in a fresh process pinned to one CPU, the patches built before and not timed. "
        "CPU time is what the block costs; wall above CPU is time the process waited for a CPU "
        "(other processes on this shared machine, or the other half on the other CPU).",
        "",
        "| rows | wall [s] | CPU [s] |",
        "|---|---:|---:|",
        *[f"| {name} | {wall:.1f} | {cpu:.1f} |" for name, wall, cpu in alone],
        "",
    ]


# ------------------------------------------------------------------ main


def main() -> int:
    import distributed

    from service.executors.dask import BLOCKS_PER_WORKER, local_cluster

    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--quick", action="store_true", help="1 run, 10 variants, 128 rays per patch (loaded machine)"
    )
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--variants", type=int, default=None)
    ap.add_argument(
        "--rays", type=int, default=None, help="rays per patch of the 50k build (default: its own)"
    )
    ap.add_argument(
        "--office-variants", type=int, default=None, help="variants of the office study (default: half)"
    )
    ap.add_argument("--no-pin", action="store_true", help="leave every worker on every CPU")
    ap.add_argument(
        "--cache",
        choices=sorted(CACHE_ROOTS),
        default="tmpfs",
        help="where the studies' and the builds' shared geometry cache lives (the builds also run on disk)",
    )
    ap.add_argument(
        "--parts",
        default="small,office,build,alone",
        help="comma-separated parts to run (development): small, office, build, alone",
    )
    args = ap.parse_args()
    global CACHE
    CACHE = args.cache
    parts_run = set(args.parts.split(","))
    which_studies = [w for w in STUDIES if w in parts_run]
    pin = not args.no_pin
    repeats = args.repeats or (1 if args.quick else 3)
    variants = args.variants or (10 if args.quick else 20)
    rays = args.rays or (128 if args.quick else None)
    office_variants = args.office_variants or (max(2, variants // 2) if args.quick else variants)
    bodies = {"small": study(variants, "small"), "office": study(office_variants, "office")}
    counts = {"small": variants, "office": office_variants}
    office_repeats = 1
    doc = ff_scene(rays)
    load_before = os.getloadavg()
    print(f"load before {load_before}", file=sys.stderr, flush=True)

    def median(runs):
        return tuple(statistics.median(x) for x in zip(*runs, strict=True))

    def study_settings(which: str, n: int | None, address: str | None) -> dict:
        if address is None:
            return {"executor": "local", "job_workers": 1}
        kw = {"executor": "dask", "dask_address": address, "job_workers": 1}
        return kw

    studies = {
        which: [
            (
                "local executor, 1 worker process",
                1,
                *median(
                    [
                        run_study(study_settings(which, None, None), bodies[which], pin, which)
                        for _ in range(repeats)
                    ]
                ),
            )
        ]
        for which in which_studies
    }
    for which in which_studies:
        print(f"local: {which} study {studies[which][0][2]:.2f} s", file=sys.stderr, flush=True)
    builds, local_ff = [], None
    if "build" in parts_run:
        local_ff = build_local(doc, pin)
        stages = {"patches": local_ff[1]["patches_s"], "ff": local_ff[1]["form_factors_s"]}
        builds.append(
            (
                "one process (the local executor's worker)",
                local_ff[0],
                stages | {"sensor rays": local_ff[1]["sensor_rays_s"]},
                {},
            )
        )
        print(f"local: 50k build {local_ff[0]:.1f} s {local_ff[1]}", file=sys.stderr, flush=True)
    limits = {}
    for n in (1, 2):
        with local_cluster(n) as lc:
            with distributed.Client(lc.scheduler_address, set_as_default=False) as cl:
                if pin:
                    pin_workers(cl)
                cl.run(warm_worker)
                limits = cl.run(thread_limits)
                cl.get_task_stream(start=time.time())  # the scheduler records tasks from now on
            for which in which_studies:
                kw = study_settings(which, n, lc.scheduler_address)
                studies[which].append(
                    (
                        f"Dask, {n} worker(s)",
                        n,
                        *median(
                            [
                                run_study(kw, bodies[which], pin, which)
                                for _ in range(office_repeats if which == "office" else repeats)
                            ]
                        ),
                    )
                )
                print(f"Dask {n}: {which} study {studies[which][-1][2]:.2f} s", file=sys.stderr, flush=True)
            plan = (
                [(0, CACHE), (0, "disk"), (BLOCKS_PER_WORKER, CACHE)] if n == 1 else [(0, CACHE), (0, "disk")]
            )
            for blocks, where in plan if "build" in parts_run else []:
                with distributed.Client(lc.scheduler_address, set_as_default=False) as cl:
                    before = cl.run(cpu_seconds)
                    wall, parts = build_on_dask(lc.scheduler_address, doc, blocks, CACHE_ROOTS[where])
                    after = cl.run(cpu_seconds)
                cpu = {w: after[w] - before[w] for w in sorted(after)}
                what = (
                    f"{blocks} row block(s)"
                    if blocks
                    else (f"{BLOCKS_PER_WORKER * n} row block(s)" if n > 1 else "one geometry task")
                )
                builds.append((f"Dask, {n} worker(s), {what}, cache on {where}", wall, parts, cpu))
                print(
                    f"Dask {n}, {what}, {where}: {wall:.1f} s {parts} cpu {cpu}", file=sys.stderr, flush=True
                )
    alone = blocks_alone(doc, pin) if "alone" in parts_run else []
    writes = fresh_writes() if "build" in parts_run else []
    print(f"blocks alone: {alone}", file=sys.stderr, flush=True)
    load_after = os.getloadavg()

    def study_lines(which: str) -> list[str]:
        rows = studies[which]
        base = rows[0][2]
        variants = counts[which]
        runs = office_repeats if which == "office" else repeats
        return [
            f"## A {variants}-variant study: {STUDIES[which]}, one geometry (median of {runs})",
            "",
            "| executor | wall [s] | vs local | per item [ms] | item tasks' own time [s] | geometry tasks [s] | rest [s] | workers' CPU [s] | busiest worker's CPU [s] |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
            *[
                f"| {name} | {t:.2f} | {t / base:.2f} × | {1000 * t / variants:.0f} | "
                + (f"{inside:.2f} | {geo:.2f} | {t - inside / n - geo:.2f} |" if inside else "— | — | — |")
                + f" {cpu:.2f} | {busiest:.2f} |"
                for name, n, t, inside, geo, cpu, busiest in rows
            ],
            "",
            f"Dask overhead at one worker: {100 * (rows[1][2] / base - 1):+.0f} % "
            f"({1000 * (rows[1][2] - base) / variants:+.0f} ms per item; target < 10 %). "
            f"Speed-up from one Dask worker to two: {rows[1][2] / rows[2][2]:.2f} × (target ≥ 1.7 ×). "
            f"In CPU time (what a loaded machine cannot hide): the busiest of two workers used "
            f"{rows[2][6]:.2f} s against {rows[1][5]:.2f} s for one, {rows[1][5] / rows[2][6]:.2f} × "
            f"(the wall-time speed-up an idle machine would give if nothing waited); one "
            f"Dask worker used {100 * (rows[1][5] / rows[0][5] - 1):+.0f} % of the local worker's CPU.",
            "",
        ]

    # the 1-minute averages: the 15-minute one remembers work done before the benchmark
    loaded = max(load_before[0], load_after[0]) > (os.cpu_count() or 1)
    lines = [
        "# The Dask executor against the local one (benchmarks/dask_bench.py)",
        "",
        *(
            [
                "**Measured on a loaded machine** (load average above the CPUs, below): the wall "
                "times and their ratios show contention, not the executor; read the CPU columns, "
                "and re-run idle (`python benchmarks/dask_bench.py`) before quoting a ratio.",
                "",
            ]
            if loaded
            else []
        ),
        f"Mode: {'--quick' if args.quick else 'full'}; median of {repeats} run(s). Load average (1, 5, 15 min) "
        f"before {tuple(round(x, 2) for x in load_before)}, after {tuple(round(x, 2) for x in load_after)}, "
        f"on {os.cpu_count()} CPUs (a shared machine when the load is above the CPUs: re-run on an idle "
        "one before quoting). "
        + (
            "Workers on every CPU (--no-pin)."
            if args.no_pin
            else "Every worker (the local executor's job worker, each Dask worker, the one-process "
            "build, each process of the blocks-alone table) pinned to one CPU of its own: one "
            "worker = one core, two workers = the machine's two cores."
        ),
        "",
        "Thread limits on the Dask workers (the last cluster): "
        + "; ".join(f"{w}: {v}" for w, v in sorted(limits.items()))
        + ". The ray tracer's threads follow the CPUs a process may use, so a pinned worker "
        "traces on one thread.",
        "",
        "Item tasks' own time: the sum over every item task on its worker; geometry tasks: "
        "their compute time (Dask's task stream); rest = wall − own time ÷ workers − geometry: "
        "scheduling, transfers, the service's own work. The local executor runs a study in one "
        "worker process, so a second local worker does not speed up one study. The office "
        "study's geometry (3,100 patches, below dask_split_patches) is one geometry task on "
        "Dask, as the local worker builds it inside its job. The shared geometry "
        f"cache of the Dask runs is on {CACHE} (``--cache``). Workers' CPU: the CPU time of the worker processes during the study (the local "
        "executor's job worker; every Dask worker, its own threads included).",
        "",
        *(line for which in which_studies for line in study_lines(which)),
        *(build_lines(doc, local_ff[1], builds, writes) if builds else []),
        *(alone_lines(alone) if alone else []),
    ]
    text = "\n".join(lines)
    print(text)
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
