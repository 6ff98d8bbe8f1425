"""Durability: SIGKILL the service with jobs queued and running, start it again on the same
data directory; every job ends succeeded or failed with a stated reason, none lost or stuck.

The service runs as a real process (``service.server.serve`` under uvicorn) on a real
SQLite file, or a real PostgreSQL database, with real worker processes.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from service.examples import small_room
from tests.service.conftest import AUTH_A, FAKE, KEY_A, REAL, needs_pipeline, on_both_backends

ROOT = Path(__file__).resolve().parents[2]
TERMINAL = ("succeeded", "failed", "cancelled")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(
    data_dir: Path, simulate: str, port: int, extra_env: dict | None = None
) -> subprocess.Popen:
    env = (
        os.environ
        | {
            "PYTHONPATH": str(ROOT),
            "HELIODON_DATA_DIR": str(data_dir),
            "HELIODON_API_KEYS": KEY_A,
            "HELIODON_SIMULATE": simulate,
            "HELIODON_PORT": str(port),
            "HELIODON_JOB_WORKERS": "1",
        }
        | (extra_env or {})
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", "from service.server import serve; serve()"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise AssertionError("the service did not start")


def poll(base: str, job_id: str, states, timeout_s: float) -> dict:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        job = httpx.get(f"{base}/v1/jobs/{job_id}", headers=AUTH_A, timeout=5).json()
        if job["state"] in states:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} stuck in {job['state']}")


@pytest.mark.parametrize(
    ("simulate", "scene", "backend"),
    [
        pytest.param(FAKE, small_room(name="sleep:1.5"), "sqlite", id="fake-engine-sqlite"),
        pytest.param(FAKE, small_room(name="sleep:1.5"), "postgresql", id="fake-engine-postgresql"),
        pytest.param(
            REAL,
            small_room(settings={"seed": 0, "quality": "draft", "rays_per_patch": 1024}),
            "sqlite",
            id="real-engine-sqlite",
            marks=needs_pipeline,
        ),
    ],
    indirect=["backend"],
)
def test_sigkill_with_jobs_queued_and_running(tmp_path, simulate, scene, job_store_url):
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    env = {"HELIODON_DATABASE_URL": job_store_url}
    proc = start_service(tmp_path, simulate, port, env)
    try:
        ids = []
        for _ in range(3):
            r = httpx.post(f"{base}/v1/jobs", json={"scene": scene}, headers=AUTH_A, timeout=10)
            assert r.status_code == 202
            ids.append(r.json()["id"])
        at_kill = poll(base, ids[0], ("running", *TERMINAL), 60)["state"]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)

    proc = start_service(tmp_path, simulate, port, env)
    try:
        jobs = [poll(base, job_id, TERMINAL, 120) for job_id in ids]
    finally:
        proc.terminate()
        proc.wait(20)
    for job in jobs:
        assert job["state"] == "succeeded" or (job["state"] == "failed" and job["error"]["detail"])
    assert [j["id"] for j in jobs] == ids
    if at_kill == "running":  # it was interrupted: run again, and says so
        assert jobs[0]["attempts"] == 2 and "re-queued" in jobs[0]["note"]


@on_both_backends
def test_recovery_requeues_then_fails_with_a_reason(job_store_url):
    """Store level: a job interrupted max_attempts times is failed, saying why."""
    from service.store import JobStore

    store = JobStore(job_store_url)
    job = store.create(owner="o", kind="scene", items=[{"name": "scene", "scene": {}}], label=None)
    assert store.claim_next().id == job.id
    assert [r.action for r in store.recover(max_attempts=2)] == ["requeued"]
    again = store.get(job.id)
    assert again.state == "queued" and "re-queued" in again.note
    store.claim_next()
    assert [r.action for r in store.recover(max_attempts=2)] == ["failed"]
    failed = store.get(job.id)
    assert failed.state == "failed" and "stopped while this job was running" in failed.error["detail"]
    store.close()
