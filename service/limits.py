"""Size limits checked before any work is queued: request bytes, patches, rays, items.

The patch and ray counts are estimates from the scene document alone (areas over the
patch and sensor spacing), cheap enough for a request handler; the engine applies its own
limits while it meshes. Exceeding a limit raises the engine's ResourceLimitError, which
the service answers with 413.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass

import numpy as np
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from engine.errors import ResourceLimitError
from engine.geometry import polygon_area_m2
from engine.scene import Scene

from .problems import problem


@dataclass(frozen=True)
class WorkEstimate:
    patches: int
    rays: int


def _cells(area_m2: float, cell_m2: float) -> float:
    """Patches (or sensor points) covering an area, as a float that may be inf."""
    with np.errstate(all="ignore"):
        n = np.float64(area_m2) / np.float64(cell_m2) if cell_m2 > 0 else np.inf
    return max(1.0, float(np.ceil(n))) if np.isfinite(n) else float("inf")


def estimate_work(scene: Scene) -> WorkEstimate:
    """Patch count (area / patch side², per side) and ray count (patches × rays per patch
    plus sensor points × sensor rays) of a scene. Counts that overflow are reported as
    ``sys.maxsize`` (always over any limit)."""
    s = scene.settings.resolved()
    cell_m2 = s.patch_size_m**2
    areas_m2 = {}
    patches = 0.0
    for surface in scene.surfaces:
        area = polygon_area_m2(np.asarray(surface.vertices, dtype=float))
        areas_m2[surface.name] = area
        sides = 2 if surface.two_sided else 1
        patches += sides * _cells(area, cell_m2)
        for aperture in surface.apertures:
            a = polygon_area_m2(np.asarray(aperture.vertices, dtype=float))
            patches += sides * _cells(a, cell_m2)
    points = 0.0
    for sensor in scene.sensors:
        if sensor.type == "grid":
            points += _cells(areas_m2.get(sensor.surface, 0.0), sensor.spacing_m**2)
        else:
            points += len(sensor.points)
    rays = patches * s.rays_per_patch + points * s.sensor_rays
    return WorkEstimate(_bounded(patches), _bounded(rays))


def _bounded(x: float) -> int:
    return int(x) if np.isfinite(x) and x < sys.maxsize else sys.maxsize


def check_work(scene: Scene, *, max_patches: int, max_rays: int) -> WorkEstimate:
    """Raise ResourceLimitError when the estimate exceeds a limit."""
    est = estimate_work(scene)
    if est.patches > max_patches:
        raise ResourceLimitError(
            f"the scene needs about {est.patches} patches, more than the limit of "
            f"{max_patches}; use a larger settings.patch_size_m",
            limit="patches",
            requested=est.patches,
            allowed=max_patches,
        )
    if est.rays > max_rays:
        raise ResourceLimitError(
            f"the scene needs about {est.rays} rays, more than the limit of {max_rays}",
            limit="rays",
            requested=est.rays,
            allowed=max_rays,
        )
    return est


def check_items(n_items: int, max_items: int) -> None:
    if n_items > max_items:
        raise ResourceLimitError(
            f"{n_items} scenes in one job, more than the limit of {max_items}",
            limit="batch_items",
            requested=n_items,
            allowed=max_items,
        )


def too_large_problem(max_bytes: int) -> dict:
    return problem(
        413,
        "too-large",
        "Request body too large",
        f"the request body exceeds the limit of {max_bytes} bytes",
        limit="request_bytes",
        allowed=max_bytes,
    )


class BodySizeLimit:
    """ASGI middleware: 413 problem+json for a body over ``max_bytes`` (declared or streamed)."""

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for key, value in scope.get("headers", []):
            if key == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = 0
                if declared > self.max_bytes:
                    await self._reject(send)
                    return
        if scope.get("method") not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        chunks, seen = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away
            chunk = message.get("body", b"")
            seen += len(chunk)
            if seen > self.max_bytes:
                await self._reject(send)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _reject(self, send: Send) -> None:
        body = json.dumps(too_large_problem(self.max_bytes)).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/problem+json"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})
