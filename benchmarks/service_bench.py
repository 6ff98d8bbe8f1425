"""Service overhead and batch economy (prints a table; never asserts times).

    python benchmarks/service_bench.py [--n 30]

1. POST /v1/simulations for the small room: p50/p95 latency vs the engine's own time for
   the same scene in this process (target: overhead < 50 ms at p50).
2. Job submissions accepted per second with the store on SQLite.
3. A 20-variant material batch vs 20 independent jobs, total wall time (target ≥ 5×).

The app runs in-process (Starlette's TestClient) with real worker processes and a real
SQLite file; one job worker, so the two batch figures compare like with like.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

KEY = "bench-key"
AUTH = {"Authorization": f"Bearer {KEY}"}


def wait(client, job_id: str) -> dict:
    while True:
        job = client.get(f"/v1/jobs/{job_id}", headers=AUTH).json()
        if job["state"] in ("succeeded", "failed", "cancelled"):
            return job
        time.sleep(0.01)


def main() -> int:
    from fastapi.testclient import TestClient

    from engine.pipeline import simulate
    from engine.scene import load_scene
    from service.core.config import ServiceSettings
    from service.examples import small_room
    from service.main import create_app

    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=30, help="requests for the latency figures")
    args = ap.parse_args()
    scene_doc = small_room(settings={"seed": 0, "quality": "draft"})
    scene = load_scene(scene_doc)
    simulate(scene)
    engine_s = []
    for _ in range(args.n):
        t = time.perf_counter()
        simulate(scene)
        engine_s.append(time.perf_counter() - t)

    settings = ServiceSettings(data_dir=Path(tempfile.mkdtemp()), api_keys=KEY, job_workers=1, sync_workers=1)
    rows = []
    with TestClient(create_app(settings)) as client:
        client.post("/v1/simulations", json=scene_doc, headers=AUTH)  # warm the worker
        http_s = []
        for _ in range(args.n):
            t = time.perf_counter()
            r = client.post("/v1/simulations", json=scene_doc, headers=AUTH)
            http_s.append(time.perf_counter() - t)
            assert r.status_code == 200, r.text
        p50, p95 = np.percentile(http_s, [50, 95])
        e50, e95 = np.percentile(engine_s, [50, 95])
        rows += [
            ("POST /v1/simulations p50 / p95 [ms]", f"{1e3 * p50:.1f} / {1e3 * p95:.1f}"),
            ("engine simulate() p50 / p95 [ms]", f"{1e3 * e50:.1f} / {1e3 * e95:.1f}"),
            ("service overhead at p50 [ms] (target < 50)", f"{1e3 * (p50 - e50):.1f}"),
        ]

        n_sub = 200
        body = {"scene": small_room(name="bench", settings={"seed": 0, "quality": "draft"})}
        t = time.perf_counter()
        ids = [client.post("/v1/jobs", json=body, headers=AUTH).json()["id"] for _ in range(n_sub)]
        rate = n_sub / (time.perf_counter() - t)
        rows.append(("job submissions accepted [1/s] (SQLite)", f"{rate:.0f}"))
        for job_id in ids:
            client.delete(f"/v1/jobs/{job_id}", headers=AUTH)
        # cancelling the running one restarted the job worker: warm the fresh worker (engine
        # imports, Embree start-up) so that neither of the timed runs below pays for it
        wait(client, client.post("/v1/jobs", json=body, headers=AUTH).json()["id"])

        refl = np.linspace(0.1, 0.8, 20)
        variants = [
            {"name": f"w{k}", "materials": {"wall": {"reflectance": float(r)}}} for k, r in enumerate(refl)
        ]
        t = time.perf_counter()
        job = client.post("/v1/jobs", json={"base": scene_doc, "variants": variants}, headers=AUTH)
        assert wait(client, job.json()["id"])["state"] == "succeeded"
        batch_s = time.perf_counter() - t
        t = time.perf_counter()
        singles = []
        for r in refl:
            doc = small_room(settings={"seed": 0, "quality": "draft"})
            doc["materials"]["wall"] = {"reflectance": float(r)}
            singles.append(client.post("/v1/jobs", json={"scene": doc}, headers=AUTH).json()["id"])
        for job_id in singles:
            assert wait(client, job_id)["state"] == "succeeded"
        single_s = time.perf_counter() - t
        rows += [
            ("20-variant batch job [s]", f"{batch_s:.2f}"),
            ("20 independent jobs [s]", f"{single_s:.2f}"),
            ("speed-up (target ≥ 5×)", f"{single_s / batch_s:.1f}×"),
        ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
