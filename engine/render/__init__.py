"""Pictures and 3-D exports of a radiosity solution (pyvista/VTK off-screen, matplotlib).

``render_solution(solution, out_dir)`` writes, for a ``Solution`` (see engine.pipeline):

- ``view-<name>-<style>.png`` for each camera (the scene's views, then the automatic
  interior / axonometric / plan views when ``render.auto_views``) and each style in
  ``render.styles`` ("natural": Reinhard tone-mapped grey luminance; "false_color":
  luminance [cd/m²] with a labelled colour bar, linear or log);
- ``map-<sensor>.png`` for each grid sensor set (illuminance [lx] or daylight factor [%]);
- ``room.vtp`` (ParaView) and ``room.glb`` (web viewers).

Nothing is written when ``render.enabled`` is false.
"""

from __future__ import annotations

import re
from pathlib import Path

from .cameras import Camera, cameras_for, ceiling_elements
from .export import write_glb, write_vtp
from .maps import illuminance_map, save_map
from .room import render_room, room_polydata
from .tonemap import log_average_cd_m2

__all__ = [
    "Camera",
    "cameras_for",
    "ceiling_elements",
    "illuminance_map",
    "render_room",
    "render_solution",
    "room_polydata",
    "slug",
]


def slug(name: str) -> str:
    """A file-name-safe form of a scene name: lower case, [a-z0-9-] only."""
    s = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
    return s or "unnamed"


def render_solution(solution, out_dir: Path, *, size_px: tuple[int, int] = (1200, 800)) -> list[Path]:
    """Write every picture and export of ``solution`` into ``out_dir``; return the paths.

    size_px : (width, height) of the automatic views [px]; scene views carry their own.
    """
    scene, patches = solution.scene, solution.patches
    if not scene.render.enabled:
        return []
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    fields = (solution.luminance_cd_m2, solution.irradiance_lx, solution.exitance_lm_m2)
    for cam in cameras_for(scene, patches, size_px):
        for style in scene.render.styles:
            path = out_dir / f"view-{slug(cam.name)}-{slug(style)}.png"
            plotter = render_room(scene, patches, *fields, cam, style, path)
            plotter.close()
            written.append(path)
    for sensor in solution.sensors:
        if sensor.grid is None:
            continue
        m = illuminance_map(sensor, scene)
        written.append(save_map(m, out_dir / f"map-{slug(sensor.name)}.png"))
    pd = room_polydata(patches, *fields)
    written.append(write_vtp(pd, out_dir / "room.vtp"))
    log_avg = log_average_cd_m2(solution.luminance_cd_m2, patches.area_m2)
    written.append(write_glb(pd, log_avg, out_dir / "room.glb"))
    return written
