"""The worker process: runs simulations sent over a pipe, sends progress back.

Started with multiprocessing's 'spawn' method; imports the engine once, then serves one
task after another. Messages to the parent (tuples):

    ("ready",)                          the engine is imported
    ("fatal", problem)                  the engine cannot be imported; the process exits
    ("progress", stage, fraction, k)    fraction [0, 1) of the whole task, k items done
    ("item", name, document | None)     one item solved (document when asked for)
    ("done",)                           the task succeeded
    ("error", problem)                  the task failed with a problem document

A batch shares one engine.cache.GeometryCache, so items that keep the geometry reuse
its patches and form factors.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

log = logging.getLogger("heliodon.worker")


def load_callable(spec: str) -> Callable:
    """``'package.module:function'`` -> the function."""
    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr or "simulate")


def make_cache() -> Any:
    """One GeometryCache for a task (variants of one geometry share it)."""
    from engine.cache import GeometryCache

    return GeometryCache()


MALLOC_MMAP_THRESHOLD_BYTES = 32 * 2**20
"""glibc's mmap threshold of a worker process (the local executor's and each Dask
worker) [bytes]: allocations below it come from the heap and are reused. A Dask nanny
starts its worker with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``), which also freezes glibc's dynamic mmap
threshold at 128 KiB: every array above 128 KiB was then a fresh mapping, zero-filled
page by page on first touch and unmapped when freed. An office item (pictures included)
took 120,000 page faults and 0.23-0.29 s of system CPU that way, 27,000-55,000 and
0.08-0.16 s in a plain process (glibc's threshold growing by itself), 8,000-11,000 and
0.05-0.07 s with this one from the start (benchmarks/SCALING.md). 32 MiB is the most
glibc's own dynamic threshold grows to on 64-bit hosts; both executors' workers set it,
so their items cost the same."""
MALLOC_TRIM_THRESHOLD_BYTES = 2 * MALLOC_MMAP_THRESHOLD_BYTES
"""Free memory [bytes] the heap keeps at its top before returning it to the system (glibc
moves it to twice the mmap threshold when it adjusts that threshold itself)."""
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
"""mallopt's parameter numbers (glibc's malloc.h)."""


@functools.cache
def steady_malloc() -> bool:
    """Set this worker process's glibc allocation thresholds
    (``MALLOC_MMAP_THRESHOLD_BYTES``, ``MALLOC_TRIM_THRESHOLD_BYTES``), once: the local
    worker at its start, a Dask worker in its first engine task. False where the C
    library is not glibc (its allocator is then left alone)."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return bool(
        mallopt(M_MMAP_THRESHOLD, MALLOC_MMAP_THRESHOLD_BYTES)
        and mallopt(M_TRIM_THRESHOLD, MALLOC_TRIM_THRESHOLD_BYTES)
    )


def make_limits(limits: dict | None) -> dict:
    """``{"limits": engine.pipeline.ResourceLimits(...)}`` keyword arguments, or none."""
    if not limits:
        return {}
    from engine.pipeline import ResourceLimits

    return {"limits": ResourceLimits(**limits)}


def item_plan(scene: Any, pictures: bool, annual: bool = False) -> Any:
    """The stage plan of one item (service.progress): its stages weighted by the cost
    model's estimate."""
    from .limits import annual_hours, estimate_work
    from .progress import annual_stage_plan, stage_plan

    if annual:
        return annual_stage_plan(estimate_work(scene), annual_hours(scene), pictures=pictures)
    return stage_plan(estimate_work(scene), pictures=pictures)


PREVIEW_INTERVAL_S = 2.0
"""Least time between two intermediate pictures of a job [s]."""


def preview_callback(simulate: Callable, scene: Any, artifact_dir: Path | None) -> dict:
    """``{"on_exitance": ...}`` writing the job's latest intermediate picture
    (``PREVIEW_NAME``, engine.render.preview) for a Southwell solve with pictures on and an
    engine that takes it; ``{}`` otherwise."""
    if (
        artifact_dir is None
        or scene.settings.solver != "southwell"
        or not scene.render.enabled
        or "on_exitance" not in inspect.signature(simulate).parameters
    ):
        return {}
    from engine.render.preview import PreviewPictures

    from .artifacts import PREVIEW_NAME

    return {
        "on_exitance": PreviewPictures(
            artifact_dir, min_interval_s=PREVIEW_INTERVAL_S, latest_name=PREVIEW_NAME, keep_all=False
        )
    }


def run_annual_item(
    item: dict, scene: Any, cache: Any, progress: Any, cancel: Any, artifact_dir, parts: tuple | None = None
) -> dict:
    """One annual item: its weather (the library's named file or the inline data), the
    annual run (engine.annual.run.simulate_annual) and its files; returns the document.
    ``parts``: (light, schedule, chunks) computed by the Dask executor's annual tasks
    (engine.annual.run.annual_result_from_chunks assembles them) instead of the run."""
    from engine.annual.run import annual_result_from_chunks, load_weather, simulate_annual
    from engine.outputs import write_annual_outputs

    weather = load_weather(scene.annual, library=item.get("weather_dir"))
    cache_dir = getattr(cache, "directory", None)
    if parts is not None:
        result = annual_result_from_chunks(scene, weather, *parts, progress=progress, geometry_cache=cache)
    else:
        chunk = {"sensor_chunk": item["sensor_chunk"]} if item.get("sensor_chunk") else {}
        result = simulate_annual(
            scene, weather, progress=progress, cancel=cancel, cache_dir=cache_dir, cache=cache, **chunk
        )
    if artifact_dir is not None:
        write_annual_outputs(result, artifact_dir, progress=progress)
    return result.document


def run_task(
    task: dict,
    simulate: Callable,
    send: Callable[[tuple], None],
    cancel: Callable[[], bool],
    cache: Any = None,
    annual_parts: tuple | None = None,
    weigh_progress: bool = True,
) -> None:
    """Solve every item of a task in order; write artifacts when ``artifact_dir`` is set.
    ``cache``: a GeometryCache to use (the Dask workers' shared one); a fresh one otherwise.
    ``annual_parts``: an annual item's split parts (``run_annual_item``), for a one-item task.
    ``weigh_progress``: False where no one hears the progress (a Dask item task): the
    stages are then not weighed by the cost model, which spares its estimate.

    Progress is one monotone fraction of the whole task (service.progress.JobProgress),
    pictures and files included; it reaches 1 only with ("done",)."""
    from engine.errors import HeliodonError
    from engine.scene import Scene

    from .artifacts import write_artifacts
    from .batches import GeometryGroups
    from .problems import internal_problem, memory_problem, problem_for_engine_error
    from .progress import UNIFORM_PLAN, JobProgress

    items = task["items"]
    n = len(items)
    batch = task.get("batch", n > 1)
    artifact_dir = Path(task["artifact_dir"]) if task.get("artifact_dir") else None
    cache = cache if cache is not None else make_cache()
    limits = make_limits(task.get("limits"))
    try:  # stored jobs were validated at submission: this rebuilds the models
        groups = GeometryGroups()  # variants of one scene: its geometry validated once
        scenes = [
            it["scene"] if isinstance(it["scene"], Scene) else groups.scene(it["scene"]) for it in items
        ]
        plans = [
            item_plan(sc, pictures=artifact_dir is not None, annual=it.get("analysis") == "annual")
            if weigh_progress
            else UNIFORM_PLAN
            for it, sc in zip(items, scenes, strict=True)
        ]
    except Exception:
        log.exception("worker: cannot read the task's scenes")
        send(("error", internal_problem()))
        return
    items_done = [0]
    job = JobProgress(
        plans,
        lambda label, fraction: send(("progress", label, fraction, items_done[0])),
        labels=[it["name"] for it in items] if batch else None,
    )
    for k, (item, scene) in enumerate(zip(items, scenes, strict=True)):
        name = item["name"]
        job.item(k)
        out = None if artifact_dir is None else artifact_dir / name if batch else artifact_dir
        try:
            if item.get("analysis") == "annual":
                document = run_annual_item(item, scene, cache, job, cancel, out, annual_parts)
            else:
                extra = preview_callback(simulate, scene, artifact_dir)
                solution = simulate(scene, cache=cache, progress=job, cancel=cancel, **limits, **extra)
                document = solution.document
                if out is not None:
                    write_artifacts(solution, out, progress=job)
        except HeliodonError as exc:
            doc = problem_for_engine_error(exc)
            send(("error", doc | ({"item": name} if batch else {})))
            return
        except MemoryError:
            send(("error", memory_problem() | ({"item": name} if batch else {})))
            return
        except Exception:
            log.exception("worker: unexpected error in item %r", name)
            send(("error", internal_problem() | ({"item": name} if batch else {})))
            return
        send(("item", name, document if task.get("return_documents") else None))
        items_done[0] = k + 1
        job.item_done()
    job.finish()
    send(("done",))


def cap_memory(limit_bytes: int) -> None:
    """Cap this process's address space (RLIMIT_AS) [bytes]; 0 leaves it alone. An
    allocation beyond it raises MemoryError in this worker only."""
    if limit_bytes <= 0:
        return
    import resource

    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = limit_bytes if hard == resource.RLIM_INFINITY else min(limit_bytes, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))


PARENT_CHECK_S = 0.25
"""How often a worker looks whether the service that started it is still there [s]."""


def watch_parent(parent_pid: int) -> None:
    """Exit this process (at once, mid-computation) when its parent has gone: checked every
    PARENT_CHECK_S by a daemon thread, so an orphan stops within a second."""
    import threading
    import time

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(0)
            time.sleep(PARENT_CHECK_S)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def worker_main(conn: Any, simulate_spec: str, memory_bytes: int = 0) -> None:
    """Entry point of a worker process: import the engine, then serve tasks until EOF."""
    from .problems import problem

    parent = os.getppid()
    watch_parent(parent)

    def orphaned() -> bool:
        return os.getppid() != parent

    try:
        simulate = load_callable(simulate_spec)
    except Exception as exc:
        conn.send(
            (
                "fatal",
                problem(
                    503,
                    "engine-unavailable",
                    "Engine unavailable",
                    f"cannot import {simulate_spec}: {exc}",
                ),
            )
        )
        return
    steady_malloc()
    cap_memory(memory_bytes)  # after the imports: the cap is for the work
    conn.send(("ready",))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        try:
            run_task(task, simulate, conn.send, orphaned)
        except (BrokenPipeError, EOFError, OSError):
            return
