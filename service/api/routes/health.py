"""Liveness, readiness and Prometheus metrics (no API key needed)."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.responses import JSONResponse

from ...metrics import CONTENT_TYPE_LATEST
from ...schemas import Health, Readiness
from ..deps import RuntimeDep

router = APIRouter(tags=["health"])


@router.get("/healthz", operation_id="getHealth", response_model=Health, summary="Liveness")
def healthz() -> Health:
    """The process answers."""
    return Health(status="ok")


@router.get(
    "/readyz",
    operation_id="getReadiness",
    response_model=Readiness,
    summary="Readiness",
    responses={503: {"model": Readiness, "description": "Not ready"}},
)
def readyz(runtime: RuntimeDep) -> JSONResponse:
    """The job store answers and the worker processes are alive."""
    try:
        runtime.store.ping()
        db = True
    except Exception:
        db = False
    checks = {
        "database": db,
        "sync_workers": runtime.sync_pool.alive(),
        "job_workers": runtime.runner.alive(),
    }
    ok = all(checks.values())
    body = Readiness(status="ready" if ok else "not ready", checks=checks)
    return JSONResponse(body.model_dump(), status_code=200 if ok else 503)


@router.get(
    "/metrics",
    operation_id="getMetrics",
    summary="Prometheus metrics",
    response_class=Response,
    responses={
        200: {
            "content": {CONTENT_TYPE_LATEST.split(";")[0]: {"schema": {"type": "string"}}},
            "description": "Prometheus text exposition format.",
        }
    },
)
def metrics(runtime: RuntimeDep) -> Response:
    """Request counts and durations [s], job counts by state, job run times [s]."""
    body = runtime.metrics.exposition(runtime.store.count_by_state())
    return Response(body, media_type=CONTENT_TYPE_LATEST)
