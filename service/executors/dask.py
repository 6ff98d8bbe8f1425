"""The Dask executor: each item of a job is one task on a Dask distributed cluster.

Needs the ``heliodon[dask]`` extra. The service connects to the scheduler at
``HELIODON_DASK_ADDRESS``; the workers run the same image (the same ``heliodon``
package), and read and write two directories they share with the service: the job
artifacts (``<data_dir>/artifacts``) and the geometry cache (``HELIODON_CACHE_DIR``).

- **Geometry once.** Items whose geometry artefact is the same (variants of one room:
  engine.cache.geometry_key) depend on one geometry task that builds it into the shared
  on-disk ``GeometryCache``; the items load it from there, never rebuild it.
- **Large form factors in row blocks.** A scene estimated at ``dask_split_patches``
  patches or more (hemisphere form factors) is built as one patches task, B independent
  row-block tasks (``engine.pipeline.form_factor_rows``: rays seeded per patch, so the
  matrix is bit for bit the same for any B) and the geometry task, which assembles them
  (``engine.formfactors.assemble_row_blocks``) and writes the artefact once. Each block
  task writes its rows to the shared cache directory and hands on only their place (no
  block travels through Dask); the artefact keeps the blocks as its form factors on
  disk (``engine.cache.save_artefact(ff_blocks=)``).
- **Items per task.** The items of one geometry go in consecutive runs of about
  ``TASK_TARGET_S`` of estimated work per task (service.batches.consecutive_tasks); a
  task re-run after its worker died skips the items this run already published.
- **Annual runs split by sensors.** An annual item is a light task (steps 1-2 of
  engine.annual.run: coefficients and sun, cached in the shared directory), per chunk of
  sensors an LM-83 counts task and an operated-light task (engine.annual.split), one
  schedule task between them, and the item task, which assembles the metrics; the
  chunks are those of the local run, so the numbers are the same.
- **Worker loss.** A worker that dies mid-task has its task re-run on another worker by
  the scheduler, at most ``distributed.scheduler.allowed-failures`` times (a setting of
  the scheduler); beyond that the job fails with a ``worker-lost`` problem naming the
  item.
- **Idempotent results.** A task writes its files in a private directory and moves each
  into place with ``os.replace``, so a re-run replaces a result whole, never duplicates or
  half-writes one.
- **One run at a time.** Each run of a job writes its id to ``<job dir>/.run``; a task of
  an older run (left on the cluster by a service that was killed) sees it is superseded,
  stops at its next check and publishes nothing.
- **Cancellation and time limits** reach running tasks through a flag file in the job's
  directory (the engine polls ``cancel`` between stages) and queued ones through
  ``Future.cancel``.
- **Where it ran.** Every attempt of a task leaves a marker (worker address, host, PID,
  time) in ``<job dir>/.attempts/``; the job record's ``placement`` and /metrics report
  them.
- **Small messages.** Scenes travel to the workers as JSON text (Dask does not walk a
  string for futures, as it walks nested lists and dicts), items of a job are submitted
  in one call, and results are gathered in one call per wake-up.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import threading
import time
import uuid
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ..batches import GeometryGroups, consecutive_tasks
from ..executor import Outcome, time_limit_problem
from ..problems import problem

if TYPE_CHECKING:
    from ..core.config import ServiceSettings
    from ..metrics import ServiceMetrics

WAIT_S = 0.05
"""Largest delay between a cancel or a time-out and the runner seeing it [s] (a task's end
wakes it at once)."""

ENGINE_SIMULATE = "engine.pipeline:simulate"
"""The engine's simulate: only its items have a geometry artefact to build first."""

BLOCKS_PER_WORKER = 3
"""Row blocks per worker of a split form-factor build (``dask_form_factor_blocks`` 0):
blocks of equal patch counts cost unequal time (the 51k office's halves 9.9 and 12.2 s
of CPU, benchmarks/results/dask.md), so each worker takes several and the one that
finishes first takes the next; each block costs its own ray tracer (0.1 s at 51k)."""

TASK_TARGET_S = 1.0
"""Estimated work [s] an item task should carry at least (the cost model,
service.progress.stage_plan, without the shared geometry): smaller items of one geometry
go several to a task (service.batches.consecutive_tasks), so that Dask's fixed cost per
task (about 15-20 ms with the attempt marker and private directory) is not paid per
25 ms item."""

DONE_DIR = ".done"
"""``<run id>-<item index>.json``: the answer of an item this run has published."""

CANCEL_FLAG = ".cancel"
RUN_FILE = ".run"
ATTEMPTS_DIR = ".attempts"


# ---------------------------------------------------------------- tasks (run on workers)

_WORKER_CACHES: dict[str, object] = {}
"""This worker process's GeometryCache per shared directory: items of one geometry that
land on the same worker also share the in-memory parts (the loaded artefact, its ray
tracer, direct light), as the items of a local worker's batch do."""


def worker_cache(cache_dir: str):
    """The worker process's GeometryCache over the shared directory ``cache_dir`` (and
    the worker's allocator made steady first: ``steady_malloc``)."""
    from engine.cache import GeometryCache

    from ..worker import steady_malloc

    steady_malloc()
    if cache_dir not in _WORKER_CACHES:
        _WORKER_CACHES[cache_dir] = GeometryCache(cache_dir)
    return _WORKER_CACHES[cache_dir]


def _where() -> dict:
    """The worker this task runs on: address, host name, process id, and the time [s]."""
    try:
        from distributed import get_worker

        address = get_worker().address
    except (ImportError, ValueError):
        address = None
    return {"worker": address, "host": socket.gethostname(), "pid": os.getpid(), "t": time.time()}


def superseded(job_dir: Path, run_id: str) -> bool:
    """True when the job's current run is another one than ``run_id`` (or none)."""
    try:
        return (job_dir / RUN_FILE).read_text("utf-8") != run_id
    except OSError:
        return True


def _stopper(job_dir: Path, run_id: str) -> Callable[[], bool]:
    """The engine's ``cancel``: the job was cancelled, or this run was superseded."""
    flag = job_dir / CANCEL_FLAG
    return lambda: flag.exists() or superseded(job_dir, run_id)


def patches_task(scene_json: str, cache_dir: str, limits: dict | None):
    """``engine.pipeline.geometry_patches`` of a scene whose form factors are split into
    row blocks; None when its artefact is in the shared cache already, ``{"error": …}``
    when the engine refuses the scene (its items then meet the same error and report it)."""
    from engine.cache import geometry_key
    from engine.pipeline import geometry_patches
    from engine.scene import Scene

    from ..worker import make_limits

    try:
        scene = Scene.model_validate_json(scene_json)
        settings = scene.settings.resolved()
        if worker_cache(cache_dir).get(geometry_key(scene, settings)) is not None:
            return None
        return geometry_patches(scene, settings, **make_limits(limits))
    except Exception as exc:
        return {"error": str(exc)}


def block_task(
    scene_json: str,
    built,
    block: int,
    blocks: int,
    job_dir: str,
    run_id: str,
    cache_dir: str,
    key: str,
):
    """Rows ``block`` of ``blocks`` (an equal share of the patches, in order) of the scene's
    hemisphere form factors (``engine.pipeline.form_factor_rows``), written to the shared
    cache directory (``GeometryCache.block_path``: one file per block, written atomically),
    or what ``built`` (the patches task's answer) says instead (None, an error).

    Returns ``{"block", "path", "rows": [start, stop]}``: only the file's name travels to
    the assembling task, never the rows. A block is a pure function of the scene and its
    rows, so a file already there (a retried task, an earlier run of the same geometry)
    is used as it is; two attempts writing it at once write the same bytes."""
    from engine.cache import save_form_factor_block
    from engine.errors import CancelledError
    from engine.pipeline import form_factor_rows
    from engine.scene import Scene

    if built is None or isinstance(built, dict):
        return built
    stop = _stopper(Path(job_dir), run_id)

    def report(stage: str, fraction: float) -> None:
        if stop():
            raise CancelledError(f"cancelled during {stage}")

    patches, _ = built
    n = patches.n_patches
    rows = slice(block * n // blocks, (block + 1) * n // blocks)
    path = worker_cache(cache_dir).block_path(key, block, blocks)
    answer = {"block": block, "path": str(path), "rows": [rows.start, rows.stop]}
    if path.exists():
        return answer
    scene = Scene.model_validate_json(scene_json)
    try:
        ff = form_factor_rows(scene, scene.settings.resolved(), patches, rows, progress=report)
    except CancelledError as exc:
        return {"error": str(exc)}
    save_form_factor_block(ff, path)
    return answer


def geometry_task(scene_json: str, cache_dir: str, limits: dict | None, built=None, *blocks) -> dict:
    """Build one scene's geometry artefact into the shared cache unless it is there; with
    ``built`` (the patches task's answer) and ``blocks`` (the row-block tasks' answers),
    from those: the blocks are assembled in row order, nothing is traced again.

    Returns ``{"key", "built": bool, "blocks": int, "where"}``; a scene the engine refuses
    returns ``built: False`` with ``error`` (its items then meet the same error and report
    it)."""
    from engine.cache import geometry_key, load_form_factor_block
    from engine.formfactors import assemble_row_blocks
    from engine.pipeline import build_geometry
    from engine.scene import Scene

    from ..worker import make_limits

    where = _where()
    try:
        scene = Scene.model_validate_json(scene_json)
        settings = scene.settings.resolved()
        cache = worker_cache(cache_dir)
        key = geometry_key(scene, settings)
        if cache.get(key) is not None:
            return {"key": key, "built": False, "blocks": 0, "where": where}
        failed = next((x for x in (built, *blocks) if isinstance(x, dict) and "error" in x), None)
        if failed is not None:
            return {"key": None, "built": False, "blocks": 0, "where": where, "error": failed["error"]}
        kw = make_limits(limits)
        t = [time.perf_counter(), time.process_time()]
        stages = {}

        def lap(name: str) -> None:
            now = [time.perf_counter(), time.process_time()]
            stages[name] = [round(now[0] - t[0], 3), round(now[1] - t[1], 3)]
            t[:] = now

        files = None
        if built is not None and blocks and all(b is not None for b in blocks):
            files = [Path(b["path"]) for b in sorted(blocks, key=lambda b: b["block"])]
            kw |= {
                "built_patches": built,
                "form_factors": assemble_row_blocks(load_form_factor_block(f) for f in files),
            }
            lap("assemble")
        art = build_geometry(scene, settings, **kw)
        lap("build")
        cache.put(art, ff_blocks=files)  # the blocks stay: the artefact's form factors on disk
        lap("write")
    except Exception as exc:
        return {"key": None, "built": False, "blocks": 0, "where": where, "error": str(exc)}
    return {
        "key": key,
        "built": True,
        "blocks": len(blocks) if "form_factors" in kw else 0,
        "where": where,
        "stages": stages,
    }


ANNUAL_ATTEMPTS_DIR = ".attempts-annual"
"""Attempt markers of an annual item's light and chunk tasks (``<kind>-<item>-<chunk>-<uuid>``)."""


def write_marker(path: Path, where: dict) -> None:
    """Write an attempt marker whole or not at all (a reader never sees it half-written)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(where), "utf-8")
    os.replace(tmp, path)


def _mark_annual(job_dir: str, kind: str, index: int, chunk: int) -> None:
    marks = Path(job_dir) / ANNUAL_ATTEMPTS_DIR
    marks.mkdir(parents=True, exist_ok=True)
    write_marker(marks / f"{kind}-{index}-{chunk}-{uuid.uuid4().hex}.json", _where())


def annual_light_task(item_json: str, index: int, cache_dir: str, job_dir: str, run_id: str):
    """Steps 1 and 2 of an annual item (engine.annual.run.annual_light: coefficients and
    sun light, read from the shared cache when there) as an engine.annual.split.AnnualLight,
    or ``{"error": …}`` (the item then meets the same error itself and reports it)."""
    from engine.annual.run import annual_light, check_annual, load_weather, with_eyes
    from engine.scene import Scene

    _mark_annual(job_dir, "light", index, 0)
    try:
        item = json.loads(item_json)
        scene = with_eyes(check_annual(Scene.model_validate(item["scene"])))
        weather = load_weather(scene.annual, library=item.get("weather_dir"))
        return annual_light(
            scene,
            weather,
            cancel=_stopper(Path(job_dir), run_id),
            cache_dir=cache_dir,
            cache=worker_cache(cache_dir),
        )
    except Exception as exc:
        return {"error": str(exc)}


def annual_slice_task(light, cols: slice):
    """The light of the sensors ``cols`` (engine.annual.split.light_columns), or the light's
    error: run where the light is, so that only a chunk's columns travel."""
    from engine.annual.split import light_columns

    return light if isinstance(light, dict) else light_columns(light, cols)


def annual_counts_task(part, job_dir: str, index: int, chunk: int):
    """engine.annual.split.shade_counts of one chunk's light ``part`` (or the light's error)."""
    from engine.annual.split import lit_records, shade_counts

    if isinstance(part, dict):
        return part
    _mark_annual(job_dir, "counts", index, chunk)
    return shade_counts(part, lit_records(part), slice(0, part.n_sensors))


def annual_schedule_task(light, *counts):
    """The LM-83 schedule over the lit records from every chunk's counts
    (engine.annual.split.schedule_from_counts); None without shade groups."""
    from engine.annual.split import schedule_from_counts

    if isinstance(light, dict):
        return light
    if not counts:
        return None
    return schedule_from_counts(sum(counts), light.n_sensors, light.n_shaded)


def annual_chunk_task(part, schedule, cols: slice, job_dir: str, index: int, chunk: int):
    """(cols, operated (L, nc), direct (L, nc)) of the sensors ``cols`` from their light
    ``part`` (engine.annual.split.operated_chunk), or the light's error."""
    from engine.annual.split import lit_records, operated_chunk

    if isinstance(part, dict):
        return part
    _mark_annual(job_dir, "chunk", index, chunk)
    return (cols, *operated_chunk(part, lit_records(part), schedule, slice(0, part.n_sensors)))


def annual_parts(geometry) -> tuple | None:
    """(light, schedule, [chunk, ...]) of an annual item's split tasks, or None (not split,
    or a task that met an error: the item then runs the whole annual run itself)."""
    if not isinstance(geometry, dict) or "annual" not in geometry:
        return None
    light, schedule, *chunks = geometry["annual"]
    if any(isinstance(x, dict) for x in (light, schedule, *chunks)):
        return None
    return light, schedule, chunks


def _publish(tmp: Path, dest: Path) -> None:
    """Move every entry of ``tmp`` into ``dest``, each replacing what a former attempt left."""
    dest.mkdir(parents=True, exist_ok=True)
    for entry in tmp.iterdir():
        target = dest / entry.name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(entry, target)


def item_task(
    item_json: str | dict,
    index: int,
    geometry: dict | None = None,
    *,
    job_dir: str,
    run_id: str,
    batch: bool,
    limits: dict | None,
    simulate_spec: str,
    cache_dir: str,
) -> dict:
    """Solve one item (``{"name", "scene"}`` as JSON text) of a job and write its artifacts
    (``<job dir>/<name>/`` in a batch, the job's directory for a single scene); ``geometry``
    is the geometry task's result (a dependency only: the artefact is read from the shared
    cache). A task of a superseded run (``RUN_FILE``) stops and writes nothing.

    Returns ``{"name", "where", "error": problem | None, "seconds"}``."""
    from ..worker import load_callable, run_task

    t0 = time.perf_counter()
    c0 = time.process_time()
    item = json.loads(item_json) if isinstance(item_json, str) else dict(item_json)
    root = Path(job_dir)
    where = _where()
    stop = _stopper(root, run_id)
    if superseded(root, run_id):
        return {"name": item["name"], "where": where, "error": None, "superseded": True, "seconds": 0.0}
    done = root / DONE_DIR / f"{run_id}-{index}.json"
    try:  # published by an earlier attempt of this run (its worker died later in the task)
        return json.loads(done.read_text("utf-8"))
    except (OSError, ValueError):
        pass
    item["scene"] = _WORKER_SCENES.scene(item["scene"])
    marks = root / ATTEMPTS_DIR
    marks.mkdir(parents=True, exist_ok=True)
    write_marker(marks / f"{index}-{uuid.uuid4().hex}.json", where)
    for stale in root.glob(f".tmp-{index}-*"):  # left by an attempt whose worker died
        shutil.rmtree(stale, ignore_errors=True)
    tmp = root / f".tmp-{index}-{uuid.uuid4().hex}"
    tmp.mkdir()
    events: list[tuple] = []
    try:
        run_task(
            {"items": [item], "artifact_dir": str(tmp), "batch": False, "limits": limits},
            load_callable(simulate_spec),
            events.append,
            stop,
            cache=worker_cache(cache_dir),
            annual_parts=annual_parts(geometry),
            weigh_progress=False,
        )
        error = next((m[1] for m in events if m[0] in ("error", "fatal")), None)
        if superseded(root, run_id):  # its error too is this stop's ("cancelled")
            return {"name": item["name"], "where": where, "error": None, "superseded": True, "seconds": 0.0}
        if error is not None:
            return {
                "name": item["name"],
                "where": where,
                "error": error | ({"item": item["name"]} if batch else {}),
                "seconds": time.perf_counter() - t0,
            }
        _publish(tmp, root / item["name"] if batch else root)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    answer = {
        "name": item["name"],
        "where": where,
        "error": None,
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": time.process_time() - c0,
    }
    done.parent.mkdir(exist_ok=True)
    write_marker(done, answer)
    return answer


def items_task(items_json: str, indices: list[int], geometry: dict | None = None, **kw) -> list[dict]:
    """Several consecutive items of a job (``items_json``: a JSON list of ``{"name",
    "scene"}``, ``indices`` their places in the job) solved one after the other by
    ``item_task``, one answer each. The batch stops at an item that fails or is
    superseded, and before the next item once the job is cancelled. Re-run whole after
    its worker died, it skips the items this run already published (``DONE_DIR``): each
    item is published once per run."""
    root = Path(kw["job_dir"])
    out = []
    for item, k in zip(json.loads(items_json), indices, strict=True):
        if out and (root / CANCEL_FLAG).exists():
            break
        out.append(item_task(item, k, geometry, **kw))
        if out[-1].get("error") is not None or out[-1].get("superseded"):
            break
    return out


# ---------------------------------------------------------------- the service side


QUIET_WORKER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
"""Dask settings for workers that spend their CPU on tasks: no statistical profiler (a
stack sample every 10 ms), the event loop's tick every second (20 ms by default), the
memory and system monitors every 1-2 s (100-500 ms). At Dask's defaults a one-thread
worker's own threads used 0.71-0.78 s of CPU per 5 s of a task's, with these 0.19-0.23 s
(measured in a pinned worker, load 8-12; benchmarks/SCALING.md). docker-compose.yml sets
them on its workers (``DASK_DISTRIBUTED__...`` variables); set them on an existing cluster."""


def local_cluster(n_workers: int, **kwargs):
    """A ``distributed.LocalCluster`` on this machine (tests, benchmarks): ``n_workers``
    single-threaded worker processes on 127.0.0.1, dynamic ports, no dashboard, the
    workers configured with ``QUIET_WORKER``."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(QUIET_WORKER):  # the workers' processes take the config of now
        return LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address=None,
            silence_logs=40,
            **kwargs,
        )


def worker_lost_problem(label: str, detail: str) -> dict:
    """The problem of a task (its items ``label``: their names, quoted) whose workers died
    too many times."""
    return problem(
        500,
        "worker-lost",
        "Worker lost",
        f"item(s) {label}: the Dask workers running it died too many times "
        f"(the scheduler's distributed.scheduler.allowed-failures): {detail}",
    )


def attempts_by_item(job_dir: Path) -> dict[int, list[dict]]:
    """The attempt markers of a job: item index -> [where it ran, ...], oldest first."""
    out: dict[int, list[dict]] = defaultdict(list)
    for path in (job_dir / ATTEMPTS_DIR).glob("*.json"):
        try:
            out[int(path.name.split("-", 1)[0])].append(json.loads(path.read_text("utf-8")))
        except (ValueError, OSError):
            continue
    for runs in out.values():
        runs.sort(key=lambda w: w.get("t", 0.0))
    return out


def annual_attempts(job_dir: Path) -> dict[tuple[str, int, int], int]:
    """Attempts of a job's annual tasks: (kind, item index, chunk) -> how many started."""
    out: dict[tuple[str, int, int], int] = defaultdict(int)
    for path in (job_dir / ANNUAL_ATTEMPTS_DIR).glob("*.json"):
        kind, item, chunk, _ = path.name.split("-", 3)
        out[(kind, int(item), int(chunk))] += 1
    return out


def placement(names: list[str], runs: dict[int, list[dict]], final: dict[int, dict]) -> list[dict]:
    """Per item that started: attempts, and where the last one ran (the item task's own
    answer when it returned, else its latest marker): schemas.ItemPlacement."""
    out = []
    for k in sorted(runs):
        last = final.get(k) or runs[k][-1]
        out.append(
            {
                "item": names[k],
                "attempts": len(runs[k]),
                "worker": last.get("worker"),
                "host": last.get("host"),
                "pid": last.get("pid"),
            }
        )
    return out


class DaskExecutor:
    """One ``distributed.Client`` for the service; its slots share it."""

    def __init__(self, settings: ServiceSettings, metrics: ServiceMetrics):
        from distributed import Client

        self.settings = settings
        self.metrics = metrics
        self.cache_dir = settings.geometry_cache_dir
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        self.client = Client(settings.dask_address, timeout=30, set_as_default=False)
        self._lock = threading.Lock()
        self._open = 0

    def slots(self, n: int) -> list[DaskSlot]:
        with self._lock:
            self._open += n
        return [DaskSlot(self) for _ in range(n)]

    def release(self) -> None:
        """A slot closed; the last one closes the client."""
        with self._lock:
            self._open -= 1
            last = self._open == 0
        if last:
            self.client.close()

    def alive(self) -> bool:
        return self.client.status == "running"

    def workers(self) -> int:
        """Workers of the cluster now."""
        return len(self.client.scheduler_info(n_workers=-1)["workers"])


GEOMETRY_STAGES = ("patches", "form factors", "sensor rays")
"""Stages of the cost model a Dask item does not pay: its geometry task built them."""


def item_costs(items: list[dict]) -> list[float]:
    """Estimated seconds of each item on a worker that has its geometry (the cost model,
    service.progress.stage_plan, less ``GEOMETRY_STAGES``); items written the same but
    for their materials share one estimate (variants of a study: one estimate). An item
    whose scene cannot be read costs ``TASK_TARGET_S`` (a task of its own)."""
    from engine.scene import Scene

    from ..limits import estimate_work
    from ..progress import stage_plan

    memo: dict[str, float] = {}
    out = []
    for item in items:
        doc = item["scene"]
        if item.get("analysis", "point_in_time") == "annual":
            out.append(TASK_TARGET_S)
            continue
        sig = json.dumps({k: v for k, v in doc.items() if k != "materials"}, sort_keys=True)
        if sig not in memo:
            try:
                plan = stage_plan(estimate_work(Scene.model_validate(doc)))
                memo[sig] = sum(s for name, s in plan.seconds if name not in GEOMETRY_STAGES)
            except Exception:
                memo[sig] = TASK_TARGET_S
        out.append(memo[sig])
    return out


_WORKER_SCENES = GeometryGroups()
"""This worker process's validated scenes (the variants of a study share one)."""


class DaskSlot:
    """Runs one job at a time as tasks on the executor's cluster."""

    def __init__(self, executor: DaskExecutor):
        self.ex = executor
        self._closed = False

    def alive(self) -> bool:
        return not self._closed and self.ex.alive()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.ex.release()

    def split_blocks(self, scene) -> int:
        """Row blocks for the scene's form factors: 0 (one geometry task) below
        ``dask_split_patches`` estimated patches, for other methods than hemisphere, and,
        with ``dask_form_factor_blocks`` 0 (automatic), on a cluster of one worker: there
        the blocks would run one after the other and only add their own costs (a ray
        tracer, a file and the assembly each; benchmarks/results/dask.md)."""
        from ..limits import estimate_work

        settings = self.ex.settings
        if scene.settings.resolved().form_factors != "hemisphere":
            return 0
        if estimate_work(scene).patches < settings.dask_split_patches:
            return 0
        if settings.dask_form_factor_blocks:
            return settings.dask_form_factor_blocks
        workers = self.ex.workers()
        return BLOCKS_PER_WORKER * workers if workers > 1 else 0

    def geometry_tasks(self, doc: dict, scene, gkey: str, task: dict, job_dir: Path, run_id: str) -> list:
        """The tasks that build one geometry: [geometry] or [patches, blocks…, geometry]."""
        client, cache_dir, limits = self.ex.client, str(self.ex.cache_dir), task["limits"]
        tag = f"{run_id}-{gkey[:16]}"
        scene_json = json.dumps(doc)
        blocks = self.split_blocks(scene)
        if not blocks:
            return [
                client.submit(geometry_task, scene_json, cache_dir, limits, key=f"heliodon-geometry-{tag}")
            ]
        built = client.submit(patches_task, scene_json, cache_dir, limits, key=f"heliodon-patches-{tag}")
        parts = [
            client.submit(
                block_task,
                scene_json,
                built,
                b,
                blocks,
                str(job_dir),
                run_id,
                cache_dir,
                gkey,
                key=f"heliodon-block-{tag}-{b}",
            )
            for b in range(blocks)
        ]
        geo = client.submit(
            geometry_task, scene_json, cache_dir, limits, built, *parts, key=f"heliodon-geometry-{tag}"
        )
        return [built, *parts, geo]

    def annual_tasks(self, item: dict, index: int, job_dir: Path, run_id: str) -> tuple[list, dict | None]:
        """An annual item's tasks, ([light, slices…, counts…, schedule, chunk…], the item task's
        ``{"annual": [light, schedule, chunk…]}``), with the item's sensors in chunks of
        ``item["sensor_chunk"]`` (engine.annual.split.SENSOR_CHUNK when unset): the light
        (steps 1-2, from the shared cache when there), per chunk its columns of the light
        (cut where the light is), its LM-83 counts (shade groups only) and, after the
        schedule from their sum, its operated light; the item task assembles the metrics. ([], None) when the scene cannot be read here (the item
        task then runs it whole and reports the error)."""
        from engine.annual.run import check_annual, with_eyes
        from engine.annual.split import SENSOR_CHUNK, sensor_chunks
        from engine.scene import Scene
        from engine.sensors import sensor_layouts

        try:
            scene = with_eyes(check_annual(Scene.model_validate(item["scene"])))
            n = sum(len(lay.points_m) for lay in sensor_layouts(scene))
        except Exception:
            return [], None
        client, jd = self.ex.client, str(job_dir)
        tag = f"{run_id}-{index}"
        chunks = sensor_chunks(n, item.get("sensor_chunk") or SENSOR_CHUNK)
        light = client.submit(
            annual_light_task,
            json.dumps(item),
            index,
            str(self.ex.cache_dir),
            jd,
            run_id,
            key=f"heliodon-annual-light-{tag}",
        )
        sliced = [
            client.submit(annual_slice_task, light, c, key=f"heliodon-annual-slice-{tag}-{j}")
            for j, c in enumerate(chunks)
        ]
        counts = []
        if scene.annual.shade_groups:
            counts = [
                client.submit(annual_counts_task, part, jd, index, j, key=f"heliodon-annual-counts-{tag}-{j}")
                for j, part in enumerate(sliced)
            ]
        schedule = client.submit(annual_schedule_task, light, *counts, key=f"heliodon-annual-schedule-{tag}")
        parts = [
            client.submit(
                annual_chunk_task, part, schedule, c, jd, index, j, key=f"heliodon-annual-chunk-{tag}-{j}"
            )
            for j, (part, c) in enumerate(zip(sliced, chunks, strict=True))
        ]
        return [light, *sliced, *counts, schedule, *parts], {"annual": [light, schedule, *parts]}

    def _submit(self, task: dict, job_dir: Path, run_id: str) -> tuple[list, list, list[list[int]]]:
        """The geometry tasks (per distinct geometry; none for an adaptive mesh, which
        builds its own) and the item tasks, in one call: the items of one geometry in
        consecutive runs of about ``TASK_TARGET_S`` of estimated
        work each (``item_costs``), an annual item alone. Returns (geometry futures, item
        task futures, the item indices of each item task)."""
        settings, client = self.ex.settings, self.ex.client
        items = task["items"]
        geometry: dict[str, list] = {}
        deps: list = [None] * len(items)
        groups: dict[str, list[int]] = defaultdict(list)  # runs within one dependency
        if settings.simulate == ENGINE_SIMULATE:
            grouping = GeometryGroups()
            for k, item in enumerate(items):
                if item.get("analysis", "point_in_time") == "annual":
                    geometry[f"annual-{k}"], deps[k] = self.annual_tasks(item, k, job_dir, run_id)
                    groups[f"annual-{k}"].append(k)
                    continue
                gkey, scene = grouping.key(item["scene"])
                if scene.settings.mesh == "adaptive":  # its own mesh: no uniform geometry to build
                    groups[f"adaptive-{gkey}"].append(k)
                    continue
                if gkey not in geometry:
                    geometry[gkey] = self.geometry_tasks(item["scene"], scene, gkey, task, job_dir, run_id)
                deps[k] = geometry[gkey][-1]
                groups[gkey].append(k)
        else:
            groups["all"] = list(range(len(items)))
        costs = item_costs(items)
        workers = max(1, self.ex.workers()) if len(items) > 1 else 1
        runs = [
            [members[j] for j in run]
            for members in groups.values()
            for run in consecutive_tasks([costs[k] for k in members], workers, TASK_TARGET_S)
        ]
        futures = client.map(
            items_task,
            [json.dumps([items[k] for k in run]) for run in runs],
            runs,
            [deps[run[0]] for run in runs],
            key=[f"heliodon-items-{run_id}-{run[0]}" for run in runs],
            job_dir=str(job_dir),
            run_id=run_id,
            batch=task["batch"],
            limits=task["limits"],
            simulate_spec=settings.simulate,
            cache_dir=str(self.ex.cache_dir),
        )
        return [f for fs in geometry.values() for f in fs], futures, runs

    def run(
        self,
        task: dict,
        *,
        time_limit_s: float,
        should_cancel: Callable[[], bool],
        on_progress: Callable[[str, float, int], None] | None = None,
    ) -> Outcome:
        from distributed import wait

        job_dir = Path(task["artifact_dir"])
        (job_dir / CANCEL_FLAG).unlink(missing_ok=True)
        run_id = f"{job_dir.name[:12]}-{uuid.uuid4().hex[:12]}"
        (job_dir / RUN_FILE).write_text(run_id, "utf-8")
        names = [it["name"] for it in task["items"]]
        m = self.ex.metrics
        geo, items, runs = self._submit(task, job_dir, run_id)
        m.dask_tasks_running.inc(len(items))
        pending = dict(enumerate(items))
        n_done = 0
        final: dict[int, dict] = {}
        outcome = Outcome("failed", executor="dask")
        deadline = time.monotonic() + time_limit_s
        try:
            while pending:
                try:  # until a task ends, or WAIT_S
                    with self.ex.client.as_current():
                        wait(list(pending.values()), timeout=WAIT_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    pass
                done = [t for t, f in pending.items() if f.done()]
                answers = self._results([pending[t] for t in done], names, [runs[t] for t in done])
                for t, task_answers in zip(done, answers, strict=True):
                    del pending[t]
                    m.dask_tasks_running.dec()
                    for k, res in zip(runs[t], task_answers, strict=False):
                        if "where" in res:
                            final[k] = res["where"]
                            m.dask_task_seconds.observe(res["seconds"])
                        if res.get("error") is not None:
                            outcome.error = res["error"]
                            return outcome
                    if len(task_answers) < len(runs[t]) or any(r.get("superseded") for r in task_answers):
                        outcome.error = problem(  # stopped by a cancel flag or another run
                            500, "internal", "Internal error", "an item task stopped before its items"
                        )
                        return outcome
                    n_done += len(runs[t])
                if pending and on_progress is not None and done:
                    on_progress("items", 0.99 * n_done / len(names), n_done)
                if not pending:
                    break
                if should_cancel():
                    outcome.state = "cancelled"
                    return outcome
                if time.monotonic() > deadline:
                    outcome.error = time_limit_problem(time_limit_s)
                    return outcome
            outcome.state = "succeeded"
            return outcome
        finally:
            if pending:  # stop the rest: queued ones at once, running ones at their next check
                (job_dir / CANCEL_FLAG).touch()
                m.dask_tasks_running.dec(len(pending))
                self.ex.client.cancel(list(pending.values()), force=True)
            outcome.note, outcome.placement = self._account(job_dir, names, geo, final, len(runs))
            if not pending:
                for stale in job_dir.glob(".tmp-*"):
                    shutil.rmtree(stale, ignore_errors=True)
            self.ex.client.cancel(geo)
            for f in items:
                f.release()

    def _results(self, futures: list, names: list[str], runs: list[list[int]]) -> list[list[dict]]:
        """The answers of ended item tasks, a list per task: those that finished in one
        gather, the others (worker lost, a task that raised) as one problem naming the
        task's items."""
        from distributed import KilledWorker

        finished = [f for f in futures if f.status == "finished"]
        got = iter(self.ex.client.gather(finished) if finished else [])
        out = []
        for f, run in zip(futures, runs, strict=True):
            if f.status == "finished":
                out.append(next(got))
                continue
            label = ", ".join(repr(names[k]) for k in run)
            try:
                f.result()
                raise RuntimeError(f"task in state {f.status}")
            except KilledWorker as exc:
                out.append([{"error": worker_lost_problem(label, str(exc))}])
            except Exception as exc:  # a task that raised: a bug on the worker's side
                detail = f"item(s) {label}: {type(exc).__name__}"
                out.append([{"error": problem(500, "internal", "Internal error", detail)}])
        return out

    def _account(
        self, job_dir: Path, names: list[str], geo: list, final: dict[int, dict], tasks: int
    ) -> tuple[str, list]:
        """Retries and builds into /metrics; the job's note and placement (where each item
        ran, attempts)."""
        runs = attempts_by_item(job_dir)
        annual = annual_attempts(job_dir)
        annual_retries = sum(max(0, n - 1) for n in annual.values())
        retries = sum(max(0, len(v) - 1) for v in runs.values()) + annual_retries
        if retries:
            self.ex.metrics.dask_task_retries.inc(retries)
        attempts = sum(len(v) for v in runs.values())
        self.ex.metrics.dask_task_attempts.inc(attempts)
        ended = [
            f for f in geo if f.done() and f.status == "finished" and f.key.startswith("heliodon-geometry-")
        ]
        answers = self.ex.client.gather(ended) if ended else []
        builds = sum(1 for a in answers if a.get("built"))
        blocks = sum(a.get("blocks", 0) for a in answers)
        if builds:
            self.ex.metrics.dask_geometry_builds.inc(builds)
        where = "; ".join(
            f"{names[k]}: " + ", ".join(f"{w['worker']} (pid {w['pid']})" for w in runs[k])
            for k in sorted(runs)
        )
        split = ""
        if annual:
            chunks = sum(1 for kind, _, _ in annual if kind == "chunk")
            split = (
                f"annual split: {chunks} sensor chunk task(s), {sum(annual.values())} annual task "
                f"attempt(s), {annual_retries} retried; "
            )
        note = (
            f"ran on Dask: {len(names)} item(s) in {tasks} task(s), {attempts} attempt(s), "
            f"{retries - annual_retries} retried, "
            f"{builds} geometry build(s) ({blocks} form-factor row block(s)); {split}{where}"
        )[:2000]
        return note, placement(names, runs, final)
