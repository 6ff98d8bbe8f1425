"""Job artifacts on local disk: result.json, a CSV per sensor set, and any pictures.

Layout under a job's directory: a single-scene job writes its files at the top level; a
batch writes one sub-directory per item, named after the item. Artifact names are the
POSIX paths relative to the job's directory (``result.json``, ``north/result.json``).
"""

from __future__ import annotations

import csv
import json
import mimetypes
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

MEDIA_TYPES = {
    ".json": "application/json",
    ".csv": "text/csv",
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".svg": "image/svg+xml",
    ".exr": "image/x-exr",
    ".hdr": "image/vnd.radiance",
    ".tif": "image/tiff",
    ".tiff": "image/tiff",
    ".txt": "text/plain",
}

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def media_type(path: Path) -> str:
    """IANA media type of an artifact, from its suffix."""
    known = MEDIA_TYPES.get(path.suffix.lower())
    return known or mimetypes.guess_type(path.name)[0] or "application/octet-stream"


def slug(name: str) -> str:
    """A file-name-safe form of a sensor set's name."""
    s = _UNSAFE.sub("_", name).strip("._") or "sensors"
    return s[:80]


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def dumps_document(document: dict) -> str:
    """The result document as JSON text (numpy values turned into lists and numbers)."""
    return json.dumps(document, indent=1, default=_json_default, allow_nan=False)


def sensor_rows(sensor: Any) -> tuple[list[str], list[list]]:
    """CSV header and rows of one sensor set: a point per row, quantities with units."""
    pts = np.asarray(sensor.points_m, dtype=float).reshape(-1, 3)
    nrm = np.asarray(sensor.normals, dtype=float).reshape(-1, 3)
    cols: dict[str, np.ndarray] = {
        "x_m": pts[:, 0],
        "y_m": pts[:, 1],
        "z_m": pts[:, 2],
        "normal_x": nrm[:, 0],
        "normal_y": nrm[:, 1],
        "normal_z": nrm[:, 2],
        "illuminance_lx": np.asarray(sensor.illuminance_lx, dtype=float),
        "noise_lx": np.asarray(sensor.noise_lx, dtype=float),
    }
    if getattr(sensor, "daylight_factor_pct", None) is not None:
        cols["daylight_factor_pct"] = np.asarray(sensor.daylight_factor_pct, dtype=float)
    grid = getattr(sensor, "grid", None)
    header = list(cols)
    data = np.column_stack([cols[h] for h in header])
    rows = [[float(x) for x in row] for row in data]
    if grid is not None:
        ij = np.asarray(grid.ij, dtype=int).reshape(-1, 2)
        header += ["row", "col"]
        rows = [[*r, int(i), int(j)] for r, (i, j) in zip(rows, ij, strict=True)]
    return header, rows


def write_sensor_csvs(sensors: Any, out_dir: Path) -> list[Path]:
    """One CSV per sensor set, ``sensors-<name>.csv``; clashing slugs get a number."""
    paths, used = [], set()
    for k, sensor in enumerate(sensors):
        stem = f"sensors-{slug(sensor.name)}"
        if stem in used:
            stem = f"{stem}-{k}"
        used.add(stem)
        header, rows = sensor_rows(sensor)
        path = out_dir / f"{stem}.csv"
        with path.open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)
        paths.append(path)
    return paths


def render_pictures(solution: Any, out_dir: Path) -> list[Path]:
    """Pictures by ``engine.render.render_solution`` where the engine has it, else none."""
    try:
        from engine.render import render_solution
    except ImportError:
        return []
    if not solution.scene.render.enabled:
        return []
    return list(render_solution(solution, out_dir))


def write_artifacts(solution: Any, out_dir: Path) -> list[Path]:
    """result.json, sensor CSVs and pictures of one solved scene, into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result = out_dir / "result.json"
    result.write_text(dumps_document(solution.document), encoding="utf-8")
    return [
        result,
        *write_sensor_csvs(solution.sensors, out_dir),
        *render_pictures(solution, out_dir),
    ]


@dataclass(frozen=True)
class ArtifactFile:
    name: str
    size_bytes: int
    media_type: str


def list_artifacts(job_dir: Path) -> list[ArtifactFile]:
    """Every file under a job's directory, sorted by name."""
    if not job_dir.is_dir():
        return []
    files = sorted(p for p in job_dir.rglob("*") if p.is_file() and not p.name.startswith("."))
    return [
        ArtifactFile(p.relative_to(job_dir).as_posix(), p.stat().st_size, media_type(p))
        for p in files
    ]


def artifact_path(job_dir: Path, name: str) -> Path | None:
    """The file for an artifact name, or None (missing, or outside the job's directory)."""
    root = job_dir.resolve()
    path = (root / name).resolve()
    if not path.is_relative_to(root) or not path.is_file():
        return None
    return path
