"""The job store itself on each back end (SQLite file, PostgreSQL database): what goes in
comes out (JSON columns, UTC instants), and the queue claim hands each job out once."""

from __future__ import annotations

import datetime as dt
import threading

from service.store import JobStore, as_utc
from tests.service.conftest import on_both_backends

ITEMS = [
    {"name": "café – östlich", "scene": {"materials": {"wall": {"reflectance": 0.123456789}}}},
    {"name": "b", "scene": {"sky": None, "flags": [True, False], "n": 3}},
]


def _submit(store: JobStore, n: int) -> list[str]:
    return [store.create(owner="o", kind="scene", items=ITEMS[:1], label=f"j{i}").id for i in range(n)]


@on_both_backends
def test_json_and_times_round_trip(job_store_url):
    store = JobStore(job_store_url)
    try:
        job = store.create(owner="o", kind="batch", items=ITEMS, label="x" * 200)
        store.claim_next()
        error = {"type": "urn:heliodon:problem:geometry", "status": 422, "detail": "é"}
        store.finish(job.id, "failed", error=error)
        back = store.get(job.id)
        assert back.items == ITEMS and back.error == error and back.label == "x" * 200
        # the same instant to the microsecond, and in UTC, whatever the session time zone
        assert as_utc(back.created_at) == job.created_at
        stamps = [as_utc(t) for t in (back.created_at, back.started_at, back.finished_at)]
        assert [t.utcoffset() for t in stamps] == [dt.timedelta(0)] * 3
        assert stamps == sorted(stamps)
    finally:
        store.close()


@on_both_backends
def test_claims_are_oldest_first(job_store_url):
    store = JobStore(job_store_url)
    try:
        ids = _submit(store, 5)
        assert [store.claim_next().id for _ in ids] == ids
        assert store.claim_next() is None
    finally:
        store.close()


@on_both_backends
def test_concurrent_claimers_take_each_job_exactly_once(job_store_url):
    store = JobStore(job_store_url)
    try:
        ids = _submit(store, 24)
        claimed: list[list[str]] = [[] for _ in range(4)]
        start = threading.Barrier(len(claimed))

        def claimer(out: list[str]) -> None:
            start.wait()
            while (job := store.claim_next()) is not None:
                out.append(job.id)

        threads = [threading.Thread(target=claimer, args=(out,)) for out in claimed]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        everything = [job_id for out in claimed for job_id in out]
        assert sorted(everything) == sorted(ids)  # none twice, none left behind
        assert store.count_by_state() == {"running": len(ids)}
        assert all(store.get(j).attempts == 1 for j in ids)
    finally:
        store.close()
