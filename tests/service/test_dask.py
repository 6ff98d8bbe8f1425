"""The Dask executor (service/executors/dask.py) on a real distributed.LocalCluster: two
worker processes, one thread each, on 127.0.0.1 with dynamic ports and no dashboard.

Shows: the same numbers as the local executor (bit for bit, same seed); variants of one
geometry build it once on the cluster; form factors built in 1, 2 and 3 row blocks on the
workers are the unsplit matrix bit for bit, and so is the job's result; a worker killed
by PID mid-study is replaced and the study succeeds with every item once, the job record
saying where each item ran and how many attempts it took; a task that keeps killing its
workers fails the job with a stated reason; cancel reaches the cluster task; a service
stopped, or SIGKILLed, mid-study re-runs it after a restart, and the killed run's
leftover task publishes nothing; the per-key quota still answers 429.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest
from fastapi.testclient import TestClient

from service.examples import small_room
from service.executors.dask import local_cluster
from service.main import create_app
from tests.service.conftest import AUTH_A, FAKE, HAVE_PIPELINE, REAL, make_settings, wait_for
from tests.service.test_engine_e2e import comparable

distributed = pytest.importorskip("distributed")
import dask  # noqa: E402

ALLOWED_FAILURES = 1
"""Worker deaths a task may cause before the scheduler gives up on it (its setting)."""


@pytest.fixture(scope="module")
def cluster():
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        lc = local_cluster(2)
        try:
            yield lc
        finally:
            lc.close()


def dask_app(cluster, data_dir, **overrides):
    settings = make_settings(data_dir, executor="dask", dask_address=cluster.scheduler_address, **overrides)
    return TestClient(create_app(settings))


def engine_app(executor: str, cluster, data_dir):
    """A service on the real engine, on the local executor or on ``cluster``."""
    if executor == "local":
        return TestClient(create_app(make_settings(data_dir, simulate=REAL)))
    return dask_app(cluster, data_dir, simulate=REAL)


def submit(c, body) -> dict:
    r = c.post("/v1/jobs", json=body, headers=AUTH_A)
    assert r.status_code == 202, r.text
    return r.json()


def first_attempt(job_dir, timeout_s=30.0) -> dict:
    """The worker of the first attempt marker of a job (written when a task starts)."""
    import json

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        marks = sorted((job_dir / ".attempts").glob("*.json")) if (job_dir / ".attempts").exists() else []
        if marks:
            return json.loads(marks[0].read_text())
        time.sleep(0.02)
    raise AssertionError("no task started")


def study(base_name: str, n: int) -> dict:
    return {
        "base": small_room(name=base_name),
        "variants": [
            {"name": f"v{k}", "materials": {"wall": {"reflectance": 0.1 + 0.1 * k}}} for k in range(n)
        ],
    }


def processing(cluster) -> int:
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as c:
        return sum(len(v) for v in c.processing().values())


@pytest.mark.skipif(not HAVE_PIPELINE, reason="engine.pipeline is not on main yet")
def test_same_numbers_as_local_and_geometry_built_once(cluster, tmp_path):
    scene = small_room(settings={"seed": 11, "quality": "draft"})
    batch = {
        "base": scene,
        "variants": [
            {"name": f"w{k}", "materials": {"wall": {"reflectance": r}}}
            for k, r in enumerate((0.3, 0.5, 0.7))
        ],
    }
    results = {}
    for executor in ("local", "dask"):
        with engine_app(executor, cluster, tmp_path / executor) as c:
            single = wait_for(c, submit(c, {"scene": scene})["id"], AUTH_A, timeout_s=120)
            many = wait_for(c, submit(c, batch)["id"], AUTH_A, timeout_s=120)
            assert single["state"] == many["state"] == "succeeded", (
                single["error"],
                single["executor"],
                many["error"],
            )
            # the record says where each item ran and in how many attempts
            assert single["executor"] == many["executor"] == executor
            assert [(p["item"], p["attempts"]) for p in many["placement"]] == [
                ("w0", 1),
                ("w1", 1),
                ("w2", 1),
            ]
            prefix = "heliodon-job-" if executor == "local" else "tcp://127.0.0.1:"
            assert all(p["worker"].startswith(prefix) and p["pid"] > 0 for p in many["placement"])
            results[executor] = [
                c.get(f"/v1/jobs/{j['id']}/result", headers=AUTH_A).json()["items"] for j in (single, many)
            ]
            if executor == "dask":
                metrics = c.get("/metrics", headers=AUTH_A).text
                notes = (single["note"], many["note"])
    for local_items, dask_items in zip(results["local"], results["dask"], strict=True):
        assert [i["name"] for i in local_items] == [i["name"] for i in dask_items]
        for a, b in zip(local_items, dask_items, strict=True):
            # on Dask every item loads the geometry the geometry task built (reused: True);
            # locally the first item of a job builds it: that flag aside, exact equality
            assert b["result"]["counts"].pop("geometry_reused") is True
            a["result"]["counts"].pop("geometry_reused")
            assert comparable(a["result"]) == comparable(b["result"])  # bit for bit
    # one geometry for both jobs (same surfaces, sensors and ray settings): the single job
    # built it, the batch found it in the shared cache; no item ever built it itself
    assert "1 geometry build(s)" in notes[0] and "0 geometry build(s)" in notes[1], notes
    # the batch's items were grouped by their estimated cost (3 × 0.17 s at draft: one
    # task per worker), and still equal the local executor's above
    assert "3 item(s) in 2 task(s)" in notes[1], notes
    assert "heliodon_dask_geometry_builds_total 1.0" in metrics
    assert len(list((tmp_path / "dask" / "geometry-cache").glob("*.npz"))) == 1
    for item in results["dask"][1]:
        assert "geometry_cache_hit" in item["result"]["timings_s"], item["result"]["timings_s"]


@pytest.mark.skipif(not HAVE_PIPELINE, reason="engine.pipeline is not on main yet")
def test_adaptive_mesh_job_builds_no_uniform_geometry(cluster, tmp_path):
    """settings.mesh = "adaptive" meshes the scene itself: on Dask no geometry task runs
    (nothing in the shared cache, no build counted) and the result equals the local
    executor's bit for bit."""
    scene = small_room(settings={"seed": 5, "quality": "draft", "mesh": "adaptive", "patch_size_m": 1.0})
    results, notes = {}, {}
    for executor in ("local", "dask"):
        with engine_app(executor, cluster, tmp_path / executor) as c:
            job = wait_for(c, submit(c, {"scene": scene})["id"], AUTH_A, timeout_s=120)
            assert job["state"] == "succeeded", job["error"]
            results[executor] = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"]
            notes[executor] = job["note"]
    assert results["dask"][0]["result"]["mesh"]["kind"] == "adaptive"
    assert comparable(results["local"][0]["result"]) == comparable(results["dask"][0]["result"])
    assert "0 geometry build(s)" in notes["dask"], notes["dask"]
    assert not list((tmp_path / "dask" / "geometry-cache").glob("*.npz"))


def test_worker_killed_mid_study_is_retried_elsewhere(cluster, tmp_path):
    with dask_app(cluster, tmp_path) as c:
        job = submit(c, study("sleep:1", 6))
        victim = first_attempt(tmp_path / "artifacts" / job["id"])
        os.kill(victim["pid"], signal.SIGKILL)
        done = wait_for(c, job["id"], AUTH_A, timeout_s=90)
        assert done["state"] == "succeeded", done
        items = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"]
        assert [i["name"] for i in items] == [f"v{k}" for k in range(6)]
        job_dir = tmp_path / "artifacts" / job["id"]
        assert sorted(p.name for p in job_dir.iterdir() if not p.name.startswith(".")) == [
            f"v{k}" for k in range(6)
        ]
        assert not list(job_dir.glob(".tmp-*"))  # no half-written attempt left
        listed = c.get(f"/v1/jobs/{job['id']}/artifacts", headers=AUTH_A).json()["artifacts"]
        assert sorted(a["name"] for a in listed if a["name"].endswith("result.json")) == [
            f"v{k}/result.json" for k in range(6)
        ]
        assert not [a for a in listed if a["name"].startswith(".")]  # markers are not artifacts
        marker = next((job_dir / ".attempts").iterdir()).name
        assert c.get(f"/v1/jobs/{job['id']}/artifacts/.attempts/{marker}", headers=AUTH_A).status_code == 404
        for k in range(6):
            assert len(list((job_dir / f"v{k}").glob("result.json"))) == 1
        # the killed task ran again: 7 attempts for 6 items, one on the dead worker's PID
        assert "7 attempt(s), 1 retried" in done["note"], done["note"]
        assert f"pid {victim['pid']}" in done["note"]
        assert done["executor"] == "dask"
        placed = {p["item"]: p for p in done["placement"]}
        assert sorted(placed) == [f"v{k}" for k in range(6)]
        assert sorted(p["attempts"] for p in placed.values()) == [1, 1, 1, 1, 1, 2]
        again = next(p for p in placed.values() if p["attempts"] == 2)
        assert again["pid"] != victim["pid"] and again["worker"] != victim["worker"]  # ran elsewhere
        assert all(p["worker"].startswith("tcp://127.0.0.1:") for p in placed.values())
        metrics = c.get("/metrics", headers=AUTH_A).text
        assert "heliodon_dask_task_retries_total 1.0" in metrics
        assert "heliodon_dask_tasks_running 0.0" in metrics
        assert "heliodon_dask_task_duration_seconds_count 6.0" in metrics  # the 6 that answered


def test_worker_killed_after_publishing_part_of_its_batch_reruns_only_the_rest(cluster, tmp_path):
    """Six 1 s items in two tasks of three (their estimated cost is small): the worker of
    a task is SIGKILLed once that task has published an item and started the next. The
    task runs again elsewhere and skips the item already published by this run: every
    item present once, the published one attempted once, the one that was running twice
    (7 attempts)."""
    with dask_app(cluster, tmp_path) as c:
        job = submit(c, study("sleep:1", 6))
        job_dir = tmp_path / "artifacts" / job["id"]

        def published_then_next_started():
            """The answer of an item published once the next item of its task has started on
            the same worker (its attempt marker), else None."""
            for path in sorted(job_dir.glob(".done/*.json")):
                k = int(path.stem.rsplit("-", 1)[1])
                answer = json.loads(path.read_text())
                if (k + 1) % 3 == 0:  # the last item of its task: no next one
                    continue
                for mark in job_dir.glob(f".attempts/{k + 1}-*.json"):
                    if json.loads(mark.read_text())["pid"] == answer["where"]["pid"]:
                        return answer
            return None

        end = time.monotonic() + 60
        while (first := published_then_next_started()) is None:
            assert time.monotonic() < end, "no item published"
            time.sleep(0.02)
        os.kill(first["where"]["pid"], signal.SIGKILL)
        out = wait_for(c, job["id"], AUTH_A, timeout_s=90)
        assert out["state"] == "succeeded", out
        assert "6 item(s) in 2 task(s)" in out["note"], out["note"]
        items = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"]
        assert [i["name"] for i in items] == [f"v{k}" for k in range(6)]
        for k in range(6):
            assert len(list((job_dir / f"v{k}").glob("result.json"))) == 1
        placed = {p["item"]: p for p in out["placement"]}
        assert placed[first["name"]]["attempts"] == 1  # published before the kill: not run again
        assert placed[first["name"]]["pid"] == first["where"]["pid"]
        assert sorted(p["attempts"] for p in placed.values()) == [1, 1, 1, 1, 1, 2]
        assert "7 attempt(s), 1 retried" in out["note"], out["note"]


def test_items_grouped_into_tasks_by_estimated_cost():
    """service.batches.consecutive_tasks: consecutive runs of about equal estimated work,
    at least one per worker, a multiple of the workers, never more tasks than items."""
    from service.batches import consecutive_tasks

    assert consecutive_tasks([0.03] * 20, 2, 1.0) == [list(range(10)), list(range(10, 20))]
    assert consecutive_tasks([0.2] * 20, 2, 1.0) == [list(range(5 * j, 5 * j + 5)) for j in range(4)]
    assert consecutive_tasks([3.0] * 4, 2, 1.0) == [[0], [1], [2], [3]]  # heavy items alone
    assert consecutive_tasks([0.1] * 3, 4, 1.0) == [[0], [1], [2]]  # more workers than items
    assert consecutive_tasks([0.04] * 20, 1, 1.0) == [list(range(20))]  # 0.8 s: one task
    assert consecutive_tasks([0.1] * 20, 1, 1.0) == [list(range(10)), list(range(10, 20))]
    # unequal costs: cut where the cumulative cost crosses half the total (3 + 1 + 1 | 5)
    assert consecutive_tasks([3.0, 1.0, 1.0, 5.0], 2, 4.0) == [[0, 1, 2], [3]]
    assert consecutive_tasks([], 2, 1.0) == []


def test_task_killing_every_worker_fails_with_a_reason(cluster, tmp_path):
    with dask_app(cluster, tmp_path) as c:
        done = wait_for(c, submit(c, study("crash", 1))["id"], AUTH_A, timeout_s=90)
        assert done["state"] == "failed"
        assert done["error"]["type"].endswith("worker-lost"), done["error"]
        assert "'v0'" in done["error"]["detail"]
        assert f"{ALLOWED_FAILURES + 1} attempt(s)" in done["note"], done["note"]
        after = wait_for(c, submit(c, {"scene": small_room()})["id"], AUTH_A, timeout_s=60)
        assert after["state"] == "succeeded"


def test_cancel_reaches_the_cluster_task(cluster, tmp_path):
    with dask_app(cluster, tmp_path) as c:
        job = submit(c, {"scene": small_room(name="sleep:60")})
        first_attempt(tmp_path / "artifacts" / job["id"])
        assert processing(cluster) == 1
        assert "heliodon_dask_tasks_running 1.0" in c.get("/metrics", headers=AUTH_A).text
        r = c.delete(f"/v1/jobs/{job['id']}", headers=AUTH_A)
        assert r.status_code == 200 and r.json()["state"] == "cancelled"
        end = time.monotonic() + 10
        while processing(cluster) and time.monotonic() < end:
            time.sleep(0.05)
        assert processing(cluster) == 0  # the 60 s task stopped on its worker


def test_time_limit_holds_on_the_cluster(cluster, tmp_path):
    with dask_app(cluster, tmp_path, job_time_limit_s=1.0) as c:
        done = wait_for(c, submit(c, {"scene": small_room(name="sleep:60")})["id"], AUTH_A, timeout_s=30)
        assert done["state"] == "failed" and done["error"]["type"].endswith("time-limit"), done
        end = time.monotonic() + 10
        while processing(cluster) and time.monotonic() < end:
            time.sleep(0.05)
        assert processing(cluster) == 0


def test_service_stopped_mid_study_finishes_it_after_restart(cluster, tmp_path):
    with dask_app(cluster, tmp_path, shutdown_grace_s=0) as c:
        job = submit(c, study("sleep:0.5", 6))
        first_attempt(tmp_path / "artifacts" / job["id"])
    with dask_app(cluster, tmp_path) as c:
        done = wait_for(c, job["id"], AUTH_A, timeout_s=90)
        assert done["state"] == "succeeded", done
        items = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"]
        assert [i["name"] for i in items] == [f"v{k}" for k in range(6)]


def test_over_the_per_key_limit_is_429_and_nothing_stored(cluster, tmp_path):
    with dask_app(cluster, tmp_path, max_active_jobs_per_key=1) as c:
        first = submit(c, {"scene": small_room(name="sleep:30")})
        r = c.post("/v1/jobs", json={"scene": small_room()}, headers=AUTH_A)
        assert r.status_code == 429 and r.headers["retry-after"] == "10"
        assert r.headers["content-type"].startswith("application/problem+json")
        listed = c.get("/v1/jobs", headers=AUTH_A).json()
        assert [j["id"] for j in listed["jobs"]] == [first["id"]]
        c.delete(f"/v1/jobs/{first['id']}", headers=AUTH_A)


def test_dask_executor_needs_an_address(tmp_path):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="HELIODON_DASK_ADDRESS"):
        make_settings(tmp_path, executor="dask")
    with pytest.raises(ValidationError, match="executor"):
        make_settings(tmp_path, executor="ray")


def artefact_entries(cache_dir) -> tuple:
    """(path, array names, meta) of the one geometry artefact in a shared cache directory."""
    import numpy as np

    (path,) = cache_dir.glob("*.npz")
    with np.load(path) as z:
        return path, set(z.files), json.loads(bytes(z["meta"]).decode())


@pytest.mark.skipif(not HAVE_PIPELINE, reason="engine.pipeline is not on main yet")
def test_form_factors_in_1_2_3_row_blocks_are_the_whole_matrix(cluster, tmp_path):
    """Every scene is split (dask_split_patches=1): the patches task, B block tasks and the
    assembling geometry task. The matrix (data, indices, pointers), the escape, back-face
    and transmitted parts equal the unsplit build's exactly, and the job's result equals
    the local executor's bit for bit (same seed)."""
    from engine.cache import GeometryCache
    from engine.pipeline import build_geometry
    from engine.scene import Scene

    scene = small_room(settings={"seed": 5, "quality": "draft"})
    sc = Scene.model_validate(scene)
    whole = build_geometry(sc, sc.settings.resolved()).form_factors
    assert whole.transmitted is not None and whole.transmitted.nnz > 0  # light through the window
    with TestClient(create_app(make_settings(tmp_path / "local", simulate=REAL))) as c:
        job = wait_for(c, submit(c, {"scene": scene})["id"], AUTH_A, timeout_s=120)
        local = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"][0]["result"]
    local["counts"].pop("geometry_reused")
    for blocks in (1, 2, 3):
        data = tmp_path / f"blocks-{blocks}"
        with dask_app(
            cluster, data, simulate=REAL, dask_split_patches=1, dask_form_factor_blocks=blocks
        ) as c:
            job = wait_for(c, submit(c, {"scene": scene})["id"], AUTH_A, timeout_s=120)
            assert job["state"] == "succeeded", job["error"]
            assert f"1 geometry build(s) ({blocks} form-factor row block(s))" in job["note"], job["note"]
            got = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"][0]["result"]
        cache_dir = data / "geometry-cache"
        path, names, meta = artefact_entries(cache_dir)
        # the row blocks stay as the artefact's form factors on disk, not written again
        assert len(meta["ff_blocks"]) == blocks and "ff.data" not in names, (blocks, meta["ff_blocks"])
        assert all((cache_dir / b / "ff.data.npy").is_file() for b in meta["ff_blocks"])
        _same_form_factors(GeometryCache(cache_dir).get(path.stem).form_factors, whole)  # read back
        assert got["counts"].pop("geometry_reused") is True
        assert comparable(got) == comparable(local), blocks  # bit for bit


def _same_form_factors(a, b) -> None:
    """Bit-for-bit equality of two FormFactors: matrix (data, indices, pointers, shape),
    escape and back-face fractions, transmitted part, ray count and method."""
    import numpy as np

    for m, w in ((a.matrix, b.matrix), (a.transmitted, b.transmitted)):
        assert m.shape == w.shape
        for part in ("data", "indices", "indptr"):
            assert np.array_equal(getattr(m, part), getattr(w, part)), part
    assert np.array_equal(a.escape_fraction, b.escape_fraction)
    assert np.array_equal(a.backface_fraction, b.backface_fraction)
    assert (a.rays, a.method) == (b.rays, b.method)


@pytest.mark.skipif(not HAVE_PIPELINE, reason="engine.pipeline is not on main yet")
def test_row_block_files_are_the_rows_in_memory_and_a_retry_reuses_them(tmp_path):
    """In process (no cluster): each block task writes its rows to the shared cache
    directory and answers only the file's name; read back, a block equals the rows
    computed in memory bit for bit; a retried block task finds its file and leaves it
    untouched (not traced again, not rewritten); the geometry task assembles the files
    into the unsplit matrix, and the artefact keeps them as its form factors on disk:
    read back, they are the unsplit matrix; with one gone, the artefact is dropped."""
    import shutil
    from pathlib import Path

    from engine.cache import GeometryCache, geometry_key, load_form_factor_block
    from engine.pipeline import build_geometry, form_factor_rows, geometry_patches
    from engine.scene import Scene
    from service.executors.dask import RUN_FILE, block_task, geometry_task

    doc = small_room(settings={"seed": 5, "quality": "draft"})
    sc = Scene.model_validate(doc)
    st = sc.settings.resolved()
    key = geometry_key(sc, st)
    built = geometry_patches(sc, st)
    n = built[0].n_patches
    job_dir, cache_dir = tmp_path / "job", tmp_path / "cache"
    job_dir.mkdir()
    (job_dir / RUN_FILE).write_text("run")
    args = (json.dumps(doc), built)
    answers = [block_task(*args, b, 3, str(job_dir), "run", str(cache_dir), key) for b in range(3)]
    assert [a["rows"] for a in answers] == [[0, n // 3], [n // 3, 2 * n // 3], [2 * n // 3, n]]
    for a in answers:
        path = Path(a["path"])
        assert path.parent == cache_dir / "blocks" / key
        _same_form_factors(
            load_form_factor_block(path), form_factor_rows(sc, st, built[0], slice(*a["rows"]))
        )
    first = Path(answers[1]["path"])

    def files() -> dict:
        return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(first.iterdir())}

    before = first.stat().st_mtime_ns, files()
    assert "ff.data.npy" in before[1] and "ff.transmitted.data.npy" in before[1]
    assert block_task(*args, 1, 3, str(job_dir), "run", str(cache_dir), key) == answers[1]
    assert (first.stat().st_mtime_ns, files()) == before
    assert [p.name for p in first.parent.iterdir() if p.name.startswith(".")] == []  # no leftovers
    done = geometry_task(json.dumps(doc), str(cache_dir), None, built, *reversed(answers))
    assert done["built"] is True and done["blocks"] == 3, done
    whole = build_geometry(sc, st).form_factors
    _same_form_factors(GeometryCache(cache_dir).get(key).form_factors, whole)  # from the blocks
    # a block gone from under the artefact: it is not read (a rebuild follows), not half-read
    shutil.rmtree(first)
    assert GeometryCache(cache_dir).get(key) is None
    assert not (cache_dir / f"{key}.npz").exists()


def test_item_task_of_a_superseded_run_publishes_nothing(tmp_path):
    """In process (no cluster): a task whose run is no longer the job's current one (the
    service that submitted it was killed and a new run started) stops at its next check
    and writes no result, neither before it starts nor mid-item."""
    from service.batches import SINGLE_ITEM
    from service.executors.dask import RUN_FILE, item_task

    job_dir = tmp_path / "job"
    job_dir.mkdir()
    item = json.dumps({"name": SINGLE_ITEM, "scene": small_room(name="sleep:30")})
    kw = dict(batch=False, limits=None, simulate_spec=FAKE, cache_dir=str(tmp_path / "cache"))
    (job_dir / RUN_FILE).write_text("new-run")
    res = item_task(item, 0, job_dir=str(job_dir), run_id="old-run", **kw)
    assert res["superseded"] is True
    assert [p.name for p in job_dir.iterdir()] == [RUN_FILE]  # not even an attempt marker
    (job_dir / RUN_FILE).write_text("old-run")
    threading.Timer(0.3, lambda: (job_dir / RUN_FILE).write_text("new-run")).start()
    res = item_task(item, 0, job_dir=str(job_dir), run_id="old-run", **kw)
    assert res.get("superseded") is True and res["error"] is None
    assert sorted(p.name for p in job_dir.iterdir()) == [".attempts", RUN_FILE]  # no result.json


def test_service_sigkilled_mid_study_ends_it_after_restart(cluster, tmp_path):
    """`heliodon serve` (a real process on executor=dask) SIGKILLed while a 4-item study
    runs on the cluster, then started again on the same data directory: the study is
    re-queued and succeeds with every item once (its record: attempts 2, dask, each item
    placed), while the killed run's task still running on a worker publishes nothing."""
    import httpx

    from tests.service.test_restart import TERMINAL, free_port, poll, start_service

    port = free_port()
    base = f"http://127.0.0.1:{port}"
    env = {"HELIODON_EXECUTOR": "dask", "HELIODON_DASK_ADDRESS": cluster.scheduler_address}
    proc = start_service(tmp_path, FAKE, port, env)
    try:
        r = httpx.post(f"{base}/v1/jobs", json=study("sleep:2", 4), headers=AUTH_A, timeout=10)
        assert r.status_code == 202
        job_id = r.json()["id"]
        first_attempt(tmp_path / "artifacts" / job_id)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    proc = start_service(tmp_path, FAKE, port, env)
    try:
        done = poll(base, job_id, TERMINAL, 120)
        items = httpx.get(f"{base}/v1/jobs/{job_id}/result", headers=AUTH_A, timeout=10).json()["items"]
    finally:
        proc.terminate()
        proc.wait(20)
    assert done["state"] == "succeeded", done
    assert done["attempts"] == 2  # the killed run, and the one after the restart
    assert [i["name"] for i in items] == [f"v{k}" for k in range(4)]
    assert done["executor"] == "dask" and sorted(p["item"] for p in done["placement"]) == [
        f"v{k}" for k in range(4)
    ]
    job_dir = tmp_path / "artifacts" / job_id
    assert sorted(p.name for p in job_dir.iterdir() if not p.name.startswith(".")) == [
        f"v{k}" for k in range(4)
    ]
    assert not list(job_dir.glob(".tmp-*"))
    # the killed run's tasks have all ended by now (2 s each); none wrote into this run
    end = time.monotonic() + 10
    while processing(cluster) and time.monotonic() < end:
        time.sleep(0.05)
    assert processing(cluster) == 0
    markers = [json.loads(p.read_text()) for p in (job_dir / ".attempts").glob("*.json")]
    assert len(markers) == 4, markers  # this run's four attempts only


# ----------------------------------------------------------------- annual runs split on the cluster

ANNUAL_CHUNK = 8
"""Sensors per chunk in these tests (HELIODON_ANNUAL_SENSOR_CHUNK): the split office's
grid and desk points make several chunks."""


def annual_job() -> dict:
    """The office with its window in two shade groups (one closed by a shade material),
    desk points and a 1 m floor grid, over two winter days of Chicago (inline weather)."""
    from tests.engine.annual.annual_scenes import chicago_days, split_window_office

    doc = split_window_office(weather_inline={"arrays": chicago_days((20, 355))})
    doc["annual"]["shade_groups"][1]["closed_material"] = "shade"
    doc["materials"]["shade"] = {"reflectance": 0.3, "transmittance": 0.04}
    doc["sensors"].append(
        {"name": "floor", "type": "grid", "surface": "floor", "height_m": 0.8, "spacing_m": 1.0}
    )
    return {"scene": doc, "analysis": "annual"}


def annual_outputs(c, job: dict) -> tuple[dict, dict]:
    """(result document without timings, {artifact name: bytes} of the .npz hourly files)."""
    import io

    import numpy as np

    doc = c.get(f"/v1/jobs/{job['id']}/result", headers=AUTH_A).json()["items"][0]["result"]
    doc["annual"].pop("timings_s", None)
    doc.pop("timings_s", None)
    arrays = {}
    for a in c.get(f"/v1/jobs/{job['id']}/artifacts", headers=AUTH_A).json()["artifacts"]:
        if a["name"].endswith(".npz"):
            raw = c.get(f"/v1/jobs/{job['id']}/artifacts/{a['name']}", headers=AUTH_A).content
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                arrays[a["name"]] = {k: z[k] for k in z.files}
    return doc, arrays


def same_outputs(a: tuple, b: tuple) -> None:
    import numpy as np

    assert json.dumps(a[0], sort_keys=True) == json.dumps(b[0], sort_keys=True)  # bit for bit
    assert sorted(a[1]) == sorted(b[1]) and a[1]
    for name in a[1]:
        assert sorted(a[1][name]) == sorted(b[1][name]), name
        for key, value in a[1][name].items():
            assert np.array_equal(value, b[1][name][key]), (name, key)


@pytest.fixture(scope="module")
def annual_local(tmp_path_factory):
    """The annual job on the local executor (same chunks): the reference."""
    from tests.engine.annual.annual_scenes import CHICAGO_EPW

    if not CHICAGO_EPW.exists():
        pytest.skip("../shared/data/weather not present")
    data = tmp_path_factory.mktemp("annual-local")
    settings = make_settings(
        data, simulate=REAL, annual_sensor_chunk=ANNUAL_CHUNK, max_request_bytes=5_000_000
    )
    with TestClient(create_app(settings)) as c:
        job = wait_for(c, submit(c, annual_job())["id"], AUTH_A, timeout_s=240)
        assert job["state"] == "succeeded", job["error"]
        return annual_outputs(c, job)


def annual_dask_app(cluster, data_dir, cache_dir):
    return dask_app(
        cluster,
        data_dir,
        simulate=REAL,
        annual_sensor_chunk=ANNUAL_CHUNK,
        max_request_bytes=5_000_000,
        cache_dir=cache_dir,
    )


@pytest.mark.skipif(not HAVE_PIPELINE, reason="engine.pipeline is not on main yet")
def test_annual_job_split_in_sensor_chunks_equals_the_local_run(cluster, tmp_path_factory, annual_local):
    """The annual job on Dask: a light task, per chunk of 8 sensors a counts task and an
    operated-light task on the two workers, the item task assembling the metrics; its
    result document and hourly files equal the local executor's bit for bit."""
    data = tmp_path_factory.mktemp("annual-dask")
    with annual_dask_app(cluster, data, tmp_path_factory.getbasetemp() / "annual-cache") as c:
        job = wait_for(c, submit(c, annual_job())["id"], AUTH_A, timeout_s=240)
        assert job["state"] == "succeeded", job["error"]
        got = annual_outputs(c, job)
    n = sum(len(s["points"]) for s in got[0]["annual"]["sensors"])
    chunks = -(-n // ANNUAL_CHUNK)
    assert chunks >= 4
    assert f"annual split: {chunks} sensor chunk task(s)" in job["note"], job["note"]
    workers = {
        json.loads(p.read_text())["pid"]
        for p in (data / "artifacts" / job["id"] / ".attempts-annual").glob("chunk-*.json")
    }
    assert len(workers) == 2  # the chunks ran on both workers
    same_outputs(got, annual_local)


@pytest.mark.skipif(not HAVE_PIPELINE, reason="engine.pipeline is not on main yet")
def test_worker_killed_during_an_annual_chunk_the_job_succeeds(cluster, tmp_path_factory, annual_local):
    """Each chunk task made slow on the workers (1 s), one worker SIGKILLed while it runs
    a chunk: the chunk runs again on the other worker (or the restarted one), the job
    succeeds, and its result is still the local run's, bit for bit."""

    def slow_chunks(delay_s: float) -> None:
        import engine.annual.split as s

        if not hasattr(s, "_fast_operated_chunk"):
            s._fast_operated_chunk = s.operated_chunk

        def slow(*args, **kwargs):
            time.sleep(delay_s)
            return s._fast_operated_chunk(*args, **kwargs)

        s.operated_chunk = slow if delay_s else s._fast_operated_chunk

    data = tmp_path_factory.mktemp("annual-kill")
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as admin:
        admin.run(slow_chunks, 1.0)
        try:
            with annual_dask_app(cluster, data, tmp_path_factory.getbasetemp() / "annual-cache") as c:
                job = submit(c, annual_job())
                marks = data / "artifacts" / job["id"] / ".attempts-annual"
                end = time.monotonic() + 120
                while time.monotonic() < end and not list(marks.glob("chunk-*.json")):
                    time.sleep(0.02)
                (first,) = sorted(marks.glob("chunk-*.json"), key=lambda p: p.stat().st_mtime)[:1]
                victim = json.loads(first.read_text())
                os.kill(victim["pid"], signal.SIGKILL)
                done = wait_for(c, job["id"], AUTH_A, timeout_s=240)
                assert done["state"] == "succeeded", done["error"]
                got = annual_outputs(c, job)
        finally:
            admin.run(slow_chunks, 0.0)
    killed = first.name.rsplit("-", 1)[0]  # chunk-<item>-<chunk>
    runs = [json.loads(p.read_text()) for p in marks.glob(f"{killed}-*.json")]
    assert len(runs) >= 2 and {r["pid"] for r in runs} - {victim["pid"]}  # ran again, elsewhere
    assert "annual split:" in done["note"] and "0 retried; " not in done["note"], done["note"]
    same_outputs(got, annual_local)
