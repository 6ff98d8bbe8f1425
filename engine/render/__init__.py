"""Pictures and 3-D exports of a radiosity solution (pyvista/VTK off-screen, matplotlib).

``render_solution(solution, out_dir)`` writes, for a ``Solution`` (see engine.pipeline):

- ``view-<name>-<style>.png`` for each camera (the scene's views, then the automatic
  interior / axonometric / plan views when ``render.auto_views``) and each style in
  ``render.styles`` ("natural": Reinhard tone-mapped grey luminance; "false_color":
  luminance [cd/m²] with a labelled colour bar, linear or log);
- ``map-<sensor>.png`` for each grid sensor set (illuminance [lx] or daylight factor [%]);
- ``room.vtp`` (ParaView) and ``room.glb`` (web viewers).

Pictures show the *apparent* luminance (``Solution.apparent_luminance_cd_m2``): glazing
shows the daylight it lets in, so windows are bright, not the dark of their reflection.
File names are unique and readable for any Unicode name: ``<name>`` is
``engine.outputs.file_stem`` of the view's or sensor set's name (the same stem as the
sensor set's CSV), with a short hash wherever the name had to change or is taken.

Nothing is written when ``render.enabled`` is false.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from pathlib import Path


def _prefer_egl_without_display() -> None:
    """Without an X or Wayland display, ask VTK for its EGL window straight away: VTK
    would first try X and print "bad X server connection" on every run before falling
    back to EGL. Set before VTK is imported; an explicit VTK_DEFAULT_OPENGL_WINDOW wins."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


_prefer_egl_without_display()

# ruff: noqa: E402  (VTK is imported below, after the window choice)
from ..outputs import file_stem
from .cameras import Camera, cameras_for, ceiling_elements
from .export import write_glb, write_vtp
from .maps import illuminance_map, save_map
from .room import (
    RoomFields,
    RoomMesh,
    render_room,
    room_fields,
    room_mesh,
    room_polydata,
    tone_map_log_average_cd_m2,
)

__all__ = [
    "Camera",
    "RoomFields",
    "RoomMesh",
    "cameras_for",
    "ceiling_elements",
    "illuminance_map",
    "render_room",
    "render_solution",
    "room_fields",
    "room_mesh",
    "room_polydata",
    "slug",
]


def slug(name: str) -> str:
    """A file-name-safe form of a scene name: lower case, [a-z0-9-] only."""
    s = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
    return s or "unnamed"


MIN_MAP_SIZE_PX = (480, 360)


def map_size_px(size_px: tuple[int, int]) -> tuple[int, int]:
    """A map's size [px]: the views' size, but no smaller than ``MIN_MAP_SIZE_PX`` (the
    title, labels and colour bar need the room)."""
    return (max(size_px[0], MIN_MAP_SIZE_PX[0]), max(size_px[1], MIN_MAP_SIZE_PX[1]))


def render_solution(
    solution,
    out_dir: Path,
    *,
    size_px: tuple[int, int] = (1200, 800),
    progress: Callable[[str, float], None] | None = None,
) -> list[Path]:
    """Write every picture and export of ``solution`` into ``out_dir``; return the paths.

    size_px : (width, height) of the automatic views and the maps [px]; scene views
        carry their own.
    progress : hears ("pictures", fraction of the files written) after each file.
    """
    scene, patches = solution.scene, solution.patches
    if not scene.render.enabled:
        return []
    report = progress or (lambda stage, fraction: None)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    views_taken: set[str] = set()
    maps_taken: set[str] = set()
    fields = room_fields(solution)
    styles = list(dict.fromkeys(scene.render.styles))
    cams = cameras_for(scene, patches, size_px)
    grids = [s for s in solution.sensors if s.grid is not None]
    total = len(cams) * len(styles) + len(grids) + 2
    meshes: dict[bool, RoomMesh] = {}  # the room with / without its ceiling, formed once

    def mesh(hide_ceiling: bool) -> RoomMesh:
        if hide_ceiling not in meshes:
            meshes[hide_ceiling] = room_mesh(patches, hide_ceiling)
        return meshes[hide_ceiling]

    report("pictures", 0.0)
    for cam in cams:
        stem = f"view-{file_stem(cam.name, views_taken)}"
        for style in styles:
            path = out_dir / f"{stem}-{slug(style)}.png"
            render_room(scene, patches, fields, cam, style, path, mesh=mesh(cam.hide_ceiling)).close()
            written.append(path)
            report("pictures", len(written) / total)
    for sensor in grids:
        m = illuminance_map(sensor, scene, size_px=map_size_px(size_px))
        written.append(save_map(m, out_dir / f"map-{file_stem(sensor.name, maps_taken)}.png"))
        report("pictures", len(written) / total)
    pd = room_polydata(patches, fields, mesh=mesh(False))
    written.append(write_vtp(pd, out_dir / "room.vtp"))
    written.append(write_glb(pd, tone_map_log_average_cd_m2(patches, fields), out_dir / "room.glb"))
    if getattr(solution, "mesh", None) is not None:  # the adaptive mesh (engine.hierarchical)
        from ..hierarchical.export import write_mesh

        written += write_mesh(solution.mesh, scene, patches, out_dir, map_size_px(size_px))
    report("pictures", 1.0)
    return written
