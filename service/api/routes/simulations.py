"""POST /v1/simulations: a small scene solved while the client waits."""

from __future__ import annotations

import time
from typing import Annotated, Any

from fastapi import APIRouter, Body, Response

from engine.scene import Scene

from ...artifacts import dumps_document
from ...errors import ProblemException
from ...examples import SCENE_EXAMPLES
from ...limits import check_work
from ...problems import problem
from ..deps import CurrentOwner, RuntimeDep
from .common import problem_responses

router = APIRouter(prefix="/v1", tags=["simulations"])


@router.post(
    "/simulations",
    operation_id="createSimulation",
    summary="Solve a small scene synchronously",
    response_model=dict[str, Any],
    responses={
        200: {
            "description": "The result document (the CLI's result.json): illuminance [lx], "
            "daylight factor [%], luminance [cd/m²], each quantity naming its unit."
        },
        **problem_responses(400, 401, 413, 422, 503, 504),
    },
)
def create_simulation(
    scene: Annotated[Scene, Body(openapi_examples=SCENE_EXAMPLES)],
    owner: CurrentOwner,
    runtime: RuntimeDep,
) -> Response:
    """Validate, run in a worker process, answer the result. Scenes over the synchronous
    size limit (estimated patches) are refused with 413: submit them as a job."""
    s = runtime.settings
    limits = {"max_patches": min(s.max_sync_patches, s.max_patches), "max_rays": s.max_rays}
    check_work(scene, **limits)
    task = {
        "items": [{"name": "scene", "scene": scene}],
        "return_documents": True,
        "batch": False,
        "limits": limits,
    }
    started = time.perf_counter()
    outcome = runtime.sync_pool.run(task, time_limit_s=s.sync_time_limit_s, wait_s=s.sync_time_limit_s)
    if outcome is None:
        raise ProblemException(
            problem(503, "busy", "All simulation workers are busy", "try again, or submit a job"),
            headers={"Retry-After": "1"},
        )
    runtime.metrics.simulation_seconds.observe(time.perf_counter() - started)
    if outcome.state != "succeeded":
        raise ProblemException(outcome.error)
    return Response(dumps_document(outcome.documents["scene"]), media_type="application/json")
