"""Files a solved scene is written to: result.json, a CSV per sensor set, pictures."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

from .pipeline import Solution


def safe_name(name: str) -> str:
    """A file-name-safe form of a user-given name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "set"


def write_sensor_csv(sensor, path: Path) -> None:
    """One row per point: position [m], normal, illuminance [lx], noise [lx], DF [%]."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        head = ["x_m", "y_m", "z_m", "nx", "ny", "nz", "illuminance_lx", "noise_lx"]
        if sensor.daylight_factor_pct is not None:
            head.append("daylight_factor_pct")
        w.writerow(head)
        for k in range(len(sensor.points_m)):
            row = [*sensor.points_m[k], *sensor.normals[k], sensor.illuminance_lx[k], sensor.noise_lx[k]]
            if sensor.daylight_factor_pct is not None:
                row.append(sensor.daylight_factor_pct[k])
            w.writerow([f"{v:.6g}" for v in row])


def write_outputs(solution: Solution, out_dir: Path, pictures: bool = True) -> list[Path]:
    """Write result.json, sensor CSVs and (when asked and enabled) pictures; return paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    path = out_dir / "result.json"
    path.write_text(json.dumps(solution.document, indent=1))
    written.append(path)
    for sensor in solution.sensors:
        p = out_dir / f"sensors_{safe_name(sensor.name)}.csv"
        write_sensor_csv(sensor, p)
        written.append(p)
    if pictures and solution.scene.render.enabled:
        try:
            from .render import render_solution
        except ImportError:
            render_solution = None
        if render_solution is not None:
            written.extend(render_solution(solution, out_dir))
    return written
