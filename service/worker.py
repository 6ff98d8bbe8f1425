"""The worker process: runs simulations sent over a pipe, sends progress back.

Started with multiprocessing's 'spawn' method; imports the engine once, then serves one
task after another. Messages to the parent (tuples):

    ("ready",)                          the engine is imported
    ("fatal", problem)                  the engine cannot be imported; the process exits
    ("progress", stage, fraction, k)    fraction [0, 1] of the whole task, k items done
    ("item", name, document | None)     one item solved (document when asked for)
    ("done",)                           the task succeeded
    ("error", problem)                  the task failed with a problem document

A batch shares one engine.cache.GeometryCache, so items that keep the geometry reuse
its patches and form factors.
"""

from __future__ import annotations

import importlib
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

log = logging.getLogger("heliodon.worker")


def load_callable(spec: str) -> Callable:
    """``'package.module:function'`` -> the function."""
    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr or "simulate")


def make_cache() -> Any:
    """One GeometryCache for a task, or None where the engine has no cache yet."""
    try:
        from engine.cache import GeometryCache
    except ImportError:
        return None
    return GeometryCache()


def make_limits(limits: dict | None) -> dict:
    """``{"limits": engine.pipeline.ResourceLimits(...)}`` keyword arguments, or none."""
    if not limits:
        return {}
    from engine.pipeline import ResourceLimits

    return {"limits": ResourceLimits(**limits)}


def run_task(
    task: dict, simulate: Callable, send: Callable[[tuple], None], cancel: Callable[[], bool]
) -> None:
    """Solve every item of a task in order; write artifacts when ``artifact_dir`` is set."""
    from engine.errors import HeliodonError
    from engine.scene import Scene

    from .artifacts import write_artifacts
    from .problems import internal_problem, problem_for_engine_error

    items = task["items"]
    n = len(items)
    batch = task.get("batch", n > 1)
    artifact_dir = Path(task["artifact_dir"]) if task.get("artifact_dir") else None
    cache = make_cache()
    limits = make_limits(task.get("limits"))
    for k, item in enumerate(items):
        name = item["name"]

        def progress(stage: str, fraction: float, k: int = k, name: str = name) -> None:
            label = f"{name}: {stage}" if batch else stage
            send(("progress", label, (k + min(max(fraction, 0.0), 1.0)) / n, k))

        try:
            scene = item["scene"]
            if not isinstance(scene, Scene):
                scene = Scene.model_validate(scene)
            solution = simulate(scene, cache=cache, progress=progress, cancel=cancel, **limits)
            if artifact_dir is not None:
                write_artifacts(solution, artifact_dir / name if batch else artifact_dir)
        except HeliodonError as exc:
            doc = problem_for_engine_error(exc)
            send(("error", doc | ({"item": name} if batch else {})))
            return
        except Exception:
            log.exception("worker: unexpected error in item %r", name)
            send(("error", internal_problem() | ({"item": name} if batch else {})))
            return
        send(("item", name, solution.document if task.get("return_documents") else None))
        send(("progress", "solved" if not batch else f"{name}: solved", (k + 1) / n, k + 1))
    send(("done",))


def worker_main(conn: Any, simulate_spec: str) -> None:
    """Entry point of a worker process: import the engine, then serve tasks until EOF."""
    from .problems import problem

    parent = os.getppid()

    def orphaned() -> bool:
        return os.getppid() != parent

    try:
        simulate = load_callable(simulate_spec)
    except Exception as exc:
        conn.send(
            (
                "fatal",
                problem(
                    503,
                    "engine-unavailable",
                    "Engine unavailable",
                    f"cannot import {simulate_spec}: {exc}",
                ),
            )
        )
        return
    conn.send(("ready",))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        try:
            run_task(task, simulate, conn.send, orphaned)
        except (BrokenPipeError, EOFError, OSError):
            return
