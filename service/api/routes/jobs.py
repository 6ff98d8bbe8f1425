"""Jobs: submit (one scene or a batch), list, poll, results, artifacts, cancel."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Body, Query, Response
from fastapi.responses import FileResponse

from ...artifacts import MEDIA_TYPES, artifact_path, list_artifacts, media_type
from ...batches import expand_job
from ...errors import ProblemException
from ...examples import JOB_EXAMPLES
from ...limits import check_items, check_work
from ...models import TERMINAL_STATES, JobRecord
from ...problems import problem
from ...schemas import (
    Artifact,
    ArtifactList,
    ItemResult,
    JobCreate,
    JobLinks,
    JobList,
    JobPublic,
    JobResult,
)
from ...store import as_utc
from ..deps import CurrentOwner, RuntimeDep, StoreDep
from .common import problem_responses

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])


def job_url(job_id: str) -> str:
    return f"/v1/jobs/{job_id}"


def to_public(job: JobRecord) -> JobPublic:
    url = job_url(job.id)
    return JobPublic(
        id=job.id,
        state=job.state,
        kind=job.kind,
        label=job.label,
        items=[item["name"] for item in job.items],
        items_done=job.items_done,
        progress=job.progress,
        stage=job.stage,
        attempts=job.attempts,
        created_at=as_utc(job.created_at),
        started_at=as_utc(job.started_at),
        finished_at=as_utc(job.finished_at),
        error=job.error,
        note=job.note,
        links=JobLinks(self=url, result=f"{url}/result", artifacts=f"{url}/artifacts"),
    )


def not_found(job_id: str) -> ProblemException:
    return ProblemException(problem(404, "not-found", "Job not found", f"no job {job_id!r} for this key"))


def owned_job(store, job_id: str, owner: str) -> JobRecord:
    job = store.get(job_id, owner)
    if job is None:
        raise not_found(job_id)
    return job


@router.post(
    "",
    operation_id="createJob",
    summary="Submit a scene or a batch",
    status_code=202,
    response_model=JobPublic,
    responses={
        202: {
            "description": "Accepted and stored; poll the Location",
            "headers": {"Location": {"description": "URL of the job", "schema": {"type": "string"}}},
        },
        **problem_responses(400, 401, 413, 422),
    },
)
def create_job(
    request: Annotated[JobCreate, Body(openapi_examples=JOB_EXAMPLES)],
    owner: CurrentOwner,
    runtime: RuntimeDep,
    response: Response,
) -> JobPublic:
    """Validate, store the job (committed before answering), and queue it."""
    s = runtime.settings
    n = len(request.scenes or request.variants or [request.scene])
    check_items(n, s.max_batch_items)
    kind, items = expand_job(request)
    for scene in (request.scene, request.base, *(x.scene for x in request.scenes or ())):
        if scene is not None:
            check_work(scene, max_patches=s.max_patches, max_rays=s.max_rays)
    job = runtime.store.create(owner=owner, kind=kind, items=items, label=request.label)
    runtime.metrics.jobs_submitted.labels(kind).inc()
    runtime.runner.wake()
    response.headers["Location"] = job_url(job.id)
    return to_public(job)


@router.get(
    "",
    operation_id="listJobs",
    summary="List the caller's jobs, newest first",
    response_model=JobList,
    responses=problem_responses(401, 422),
)
def list_jobs(
    store: StoreDep,
    owner: CurrentOwner,
    limit: Annotated[int, Query(ge=1, le=100, description="Page size [-].")] = 20,
    offset: Annotated[int, Query(ge=0, le=10_000_000, description="Jobs to skip [-].")] = 0,
) -> JobList:
    jobs, total = store.list_jobs(owner, limit=limit, offset=offset)
    nxt = f"/v1/jobs?limit={limit}&offset={offset + limit}" if offset + limit < total else None
    return JobList(jobs=[to_public(j) for j in jobs], total=total, limit=limit, offset=offset, next=nxt)


@router.get(
    "/{job_id}",
    operation_id="getJob",
    summary="A job's state, progress and error",
    response_model=JobPublic,
    responses=problem_responses(401, 404, 422),
)
def get_job(job_id: str, store: StoreDep, owner: CurrentOwner) -> JobPublic:
    return to_public(owned_job(store, job_id, owner))


@router.get(
    "/{job_id}/result",
    operation_id="getJobResult",
    summary="The result documents of a succeeded job",
    response_model=JobResult,
    responses=problem_responses(401, 404, 409, 422),
)
def get_job_result(job_id: str, runtime: RuntimeDep, owner: CurrentOwner) -> JobResult:
    job = owned_job(runtime.store, job_id, owner)
    if job.state != "succeeded":
        raise ProblemException(
            problem(409, "not-succeeded", "No result", f"the job is {job.state}", state=job.state)
        )
    job_dir = runtime.settings.artifacts_dir / job.id
    items = []
    for item in job.items:
        path = job_dir / "result.json" if job.kind == "scene" else job_dir / item["name"] / "result.json"
        items.append(ItemResult(name=item["name"], result=json.loads(path.read_text("utf-8"))))
    return JobResult(job_id=job.id, items=items)


@router.get(
    "/{job_id}/artifacts",
    operation_id="listJobArtifacts",
    summary="Files a job wrote: result.json, sensor CSVs, pictures",
    response_model=ArtifactList,
    responses=problem_responses(401, 404, 422),
)
def list_job_artifacts(job_id: str, runtime: RuntimeDep, owner: CurrentOwner) -> ArtifactList:
    job = owned_job(runtime.store, job_id, owner)
    files = list_artifacts(runtime.settings.artifacts_dir / job.id) if job.state == "succeeded" else []
    url = job_url(job.id)
    return ArtifactList(
        job_id=job.id,
        artifacts=[
            Artifact(
                name=f.name,
                media_type=f.media_type,
                size_bytes=f.size_bytes,
                href=f"{url}/artifacts/{f.name}",
            )
            for f in files
        ],
    )


@router.get(
    "/{job_id}/artifacts/{name:path}",
    operation_id="getJobArtifact",
    summary="One artifact file",
    response_class=FileResponse,
    responses={
        200: {
            "description": "The file, with its media type",
            "content": {
                t: {"schema": {"type": "string", "format": "binary"}}
                for t in sorted(set(MEDIA_TYPES.values()) | {"application/octet-stream"})
            },
        },
        **problem_responses(401, 404, 422),
    },
)
def get_job_artifact(job_id: str, name: str, runtime: RuntimeDep, owner: CurrentOwner) -> FileResponse:
    job = owned_job(runtime.store, job_id, owner)
    path = artifact_path(runtime.settings.artifacts_dir / job.id, name) if job.state == "succeeded" else None
    if path is None:
        raise ProblemException(problem(404, "not-found", "Artifact not found", f"no artifact {name!r}"))
    return FileResponse(path, media_type=media_type(path))


@router.delete(
    "/{job_id}",
    operation_id="cancelJob",
    summary="Cancel a job (stops its worker process)",
    response_model=JobPublic,
    responses=problem_responses(401, 404, 409, 422),
)
def cancel_job(job_id: str, runtime: RuntimeDep, owner: CurrentOwner) -> JobPublic:
    job = owned_job(runtime.store, job_id, owner)
    if job.state in TERMINAL_STATES - {"cancelled"}:
        raise ProblemException(
            problem(409, "finished", "Job already finished", f"the job is {job.state}", state=job.state)
        )
    job = runtime.store.request_cancel(job_id, owner)
    if job is not None and job.state == "running":
        runtime.runner.cancel(job_id, wait_s=10.0)
        job = runtime.store.get(job_id, owner)
    return to_public(job)
