"""Expand a job request into named scenes: ``[{"name": str, "scene": dict}, ...]``."""

from __future__ import annotations

import hashlib
import json

from pydantic import ValidationError

from engine.errors import SceneError
from engine.scene import Scene

from .schemas import JobCreate, Variant

SINGLE_ITEM = "scene"


def _first_error(exc: ValidationError) -> tuple[tuple, str]:
    err = exc.errors()[0]
    return tuple(err.get("loc", ())), str(err.get("msg", "invalid"))


def apply_variant(base: dict, variant: Variant) -> dict:
    """The base scene document with the variant's overrides applied (a new dict)."""
    doc = dict(base)
    if variant.materials is not None:
        doc["materials"] = {
            **base["materials"],
            **{k: m.model_dump(mode="json") for k, m in variant.materials.items()},
        }
    if variant.luminaires is not None:
        doc["luminaires"] = [lum.model_dump(mode="json") for lum in variant.luminaires]
    if "sky" in variant.model_fields_set:
        doc["sky"] = None if variant.sky is None else variant.sky.model_dump(mode="json")
    return doc


def _unique(names: list[str], where: str) -> None:
    seen: set[str] = set()
    for k, name in enumerate(names):
        if name in seen:
            raise SceneError((where, k, "name"), f"duplicate name {name!r}")
        seen.add(name)


def expand_job(
    req: JobCreate, weather_dir: str | None = None, sensor_chunk: int | None = None
) -> tuple[str, list[dict]]:
    """(kind, items) of a job request; raises SceneError naming the variant's field. An
    annual job's items carry ``analysis: "annual"``, the weather library's folder and
    ``sensor_chunk`` (sensors per chunk of the run's steps 3-4, engine.annual.split; None:
    the engine's default), which both executors use, so their numbers are the same."""
    kind, items = _expand(req)
    if req.analysis == "annual":
        extra = {"analysis": "annual", "weather_dir": weather_dir, "sensor_chunk": sensor_chunk}
        items = [it | extra for it in items]
    return kind, items


def _expand(req: JobCreate) -> tuple[str, list[dict]]:
    if req.scene is not None:
        return "scene", [{"name": SINGLE_ITEM, "scene": req.scene.model_dump(mode="json")}]
    if req.scenes is not None:
        _unique([s.name for s in req.scenes], "scenes")
        return "batch", [{"name": s.name, "scene": s.scene.model_dump(mode="json")} for s in req.scenes]
    assert req.base is not None and req.variants is not None
    _unique([v.name for v in req.variants], "variants")
    base = req.base.model_dump(mode="json")
    items = []
    for k, variant in enumerate(req.variants):
        doc = apply_variant(base, variant)
        try:
            Scene.model_validate(doc)
        except ValidationError as exc:
            loc, msg = _first_error(exc)
            raise SceneError(("variants", k, *loc), msg) from None
        items.append({"name": variant.name, "scene": doc})
    return "batch", items


class GeometryGroups:
    """Scenes of a job's items without validating every item's scene whole: items written
    the same but for their materials share the first one's validated scene, and only their
    materials (the glazing's τ is in the geometry key) are validated. Items of a stored job
    were validated whole at submission; this rebuilds their models."""

    def __init__(self, keep: int = 64):
        self._first: dict[str, object] = {}
        self._keep = keep

    def _reuse(self, doc: dict, fields) -> object:
        """A Scene of ``doc``: the remembered one whose ``fields`` are written the same,
        with ``doc``'s materials, or ``doc`` validated (the last ``keep`` remembered)."""
        from engine.scene import Material, Scene

        raw = json.dumps([doc.get(k) for k in fields], sort_keys=True)
        digest = hashlib.sha256(raw.encode()).hexdigest()
        first = self._first.get(digest)
        if first is None:
            if len(self._first) >= self._keep:
                del self._first[next(iter(self._first))]
            first = self._first[digest] = Scene.model_validate(doc)
            return first
        materials = {k: Material.model_validate(m) for k, m in doc["materials"].items()}
        return first.model_copy(update={"materials": materials})

    def scene(self, doc: dict):
        """The Scene of ``doc``: everything but its materials validated once."""
        return self._reuse(doc, sorted(k for k in doc if k != "materials"))

    def key(self, doc: dict):
        """(engine.cache.geometry_key of the scene ``doc``, a Scene with its geometry and
        materials: its sky and luminaires may be another item's)."""
        from engine.cache import geometry_key

        scene = self._reuse(doc, ("surfaces", "sensors", "settings"))
        return geometry_key(scene, scene.settings.resolved()), scene


def consecutive_tasks(costs_s: list[float], workers: int, target_s: float) -> list[list[int]]:
    """Items ``0..n-1`` (estimated costs ``costs_s`` [s]) grouped into consecutive runs,
    one task each: as many tasks as give each about ``target_s`` of work, at least one per
    worker while there are items, at most one per item; the runs cut where the cumulative
    cost crosses equal shares of the total, so the tasks carry about equal work. The
    number of tasks is rounded up to a multiple of ``workers`` (each worker as many).

    A task's fixed cost (scheduling, its attempt marker, its private directory:
    benchmarks/SCALING.md) is then paid once per run of items, not once per item."""
    n = len(costs_s)
    if n == 0:
        return []
    total = float(sum(costs_s))
    wanted = max(1, int(total // target_s)) if target_s > 0 else n
    tasks = min(n, -(-wanted // max(1, workers)) * max(1, workers))  # a multiple of the workers
    runs: list[list[int]] = []
    start, cum = 0, 0.0
    for k, c in enumerate(costs_s):
        cum += c
        left_items, left_tasks = n - (k + 1), tasks - len(runs) - 1
        if left_tasks == 0:
            break
        # cut after k when its share is reached, or when the rest needs every item alone
        if cum >= total * (len(runs) + 1) / tasks * (1 - 1e-9) or left_items == left_tasks:
            runs.append(list(range(start, k + 1)))
            start = k + 1
    runs.append(list(range(start, n)))
    return runs
