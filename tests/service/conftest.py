"""Fixtures for the service tests: settings on a temporary data dir, a running app."""

from __future__ import annotations

import importlib.util
import time

import pytest
from fastapi.testclient import TestClient

from service.core.config import ServiceSettings
from service.main import create_app

FAKE = "tests.service.fake_engine:simulate"
REAL = "engine.pipeline:simulate"
KEY_A, KEY_B = "key-alpha-0123456789", "key-bravo-9876543210"
AUTH_A = {"Authorization": f"Bearer {KEY_A}"}
AUTH_B = {"Authorization": f"Bearer {KEY_B}"}

HAVE_PIPELINE = importlib.util.find_spec("engine.pipeline") is not None
needs_pipeline = pytest.mark.skipif(
    not HAVE_PIPELINE, reason="engine.pipeline (the lead's engine issue) is not on main yet"
)


def make_settings(data_dir, **overrides) -> ServiceSettings:
    values = dict(
        data_dir=data_dir,
        api_keys=f"{KEY_A},{KEY_B}",
        simulate=FAKE,
        job_workers=1,
        sync_workers=1,
        max_request_bytes=200_000,
        max_sync_patches=2_000,
    )
    values.update(overrides)
    return ServiceSettings(**values)


def wait_for(
    client,
    job_id: str,
    headers: dict,
    *,
    states=("succeeded", "failed", "cancelled"),
    timeout_s: float = 30.0,
) -> dict:
    """Poll a job until its state is one of ``states``; fail the test on time-out."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        job = client.get(f"/v1/jobs/{job_id}", headers=headers).json()
        if job["state"] in states:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} still {job['state']} after {timeout_s} s")


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = make_settings(tmp_path_factory.mktemp("svc"))
    with TestClient(create_app(settings)) as c:
        yield c
