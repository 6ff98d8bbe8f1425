"""Fixtures for the service tests: settings on a temporary data dir, a running app."""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service.core.config import ServiceSettings
from service.main import create_app
from tests.service.pg import pg_cluster  # noqa: F401  (the session fixture)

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


# The job store's back ends. Tests marked ``on_both_backends`` run on each (the PostgreSQL
# one on the throwaway cluster of tests/service/pg.py); every other test uses SQLite.
BACKENDS = ("sqlite", "postgresql")
on_both_backends = pytest.mark.parametrize("backend", BACKENDS, indirect=True, scope="module")


@pytest.fixture(scope="module")
def backend(request) -> str:
    """The job store's back end: sqlite (the default) or postgresql (``on_both_backends``)."""
    return getattr(request, "param", "sqlite")


@contextmanager
def store_url(backend: str, request, data_dir: Path) -> Iterator[str]:
    """SQLAlchemy URL of an empty job store: a SQLite file in ``data_dir`` (the service's
    default place) or a new database on the session's PostgreSQL cluster."""
    if backend == "sqlite":
        yield f"sqlite:///{(data_dir / 'jobs.sqlite3').resolve()}"
    else:
        with request.getfixturevalue("pg_cluster").database() as url:
            yield url


@pytest.fixture
def job_store_url(backend, request, tmp_path) -> Iterator[str]:
    """An empty job store for one test (SQLite under ``tmp_path``, or PostgreSQL)."""
    with store_url(backend, request, tmp_path) as url:
        yield url


@pytest.fixture(scope="module")
def client(tmp_path_factory, backend, request):
    data_dir = tmp_path_factory.mktemp("svc")
    with store_url(backend, request, data_dir) as url:
        settings = make_settings(data_dir, database_url=url)
        with TestClient(create_app(settings)) as c:
            yield c
