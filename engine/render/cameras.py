"""Cameras: the scene's own views and the automatic interior, axonometric and plan views.

Automatic views (``render.auto_views``):

- ``interior``: eye level (1.6 m above the floor, at most 60 % of the room height), from
  just inside the bounds opposite the main window (the largest aperture), looking at the
  window's centre; a room without apertures looks level (at eye height) from a corner
  toward the luminaires' centroid in plan, and a room with neither toward its centre.
- ``axonometric``: parallel projection from outside and above (35° elevation, 35° off the
  window's axis), looking toward the main window wall. Walls between camera and room are
  seen from their back and culled: the cut-away shows the room's inside.
- ``plan``: parallel projection straight down, +y up in the picture, the ceiling removed.

The ceiling is every element whose normal points down (n_z < -0.9) and whose centre lies
in the top 10 % of the bounds' height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..patches import PatchSet
from ..scene import Scene, View

EYE_HEIGHT_M = 1.6
AXO_ELEVATION_DEG = 35.0
AXO_AZIMUTH_DEG = 35.0


@dataclass(frozen=True)
class Camera:
    """Everything a picture needs about its viewpoint.

    position_m, target_m : (3,) [m]; up : (3,) unit vector
    fov_deg : vertical field of view [deg] (perspective only)
    parallel_scale_m : half the picture height in world units [m] (parallel only)
    """

    name: str
    position_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_deg: float
    width_px: int
    height_px: int
    parallel: bool = False
    parallel_scale_m: float = 1.0
    hide_ceiling: bool = False
    plan: bool = False


def camera_from_view(view: View) -> Camera:
    """A scene ``View`` as a perspective camera."""
    return Camera(
        name=view.name,
        position_m=tuple(view.position),
        target_m=tuple(view.target),
        up=tuple(view.up),
        fov_deg=view.fov_deg,
        width_px=view.width_px,
        height_px=view.height_px,
    )


def ceiling_elements(patches: PatchSet, top_fraction: float = 0.1) -> frozenset[int]:
    """Elements facing down (n_z < -0.9) with their centre in the top of the bounds."""
    lo, hi = patches.bounds_m[:, 2]
    z_min = hi - top_fraction * max(hi - lo, 1e-9)
    out = set()
    for e in range(len(patches.elements)):
        mask = (patches.element == e) & (patches.side == 1)
        if not mask.any():
            continue
        n = patches.normal[mask][0]
        z = np.average(patches.centroid_m[mask, 2], weights=patches.area_m2[mask])
        if n[2] < -0.9 and z >= z_min:
            out.add(e)
    return frozenset(out)


def main_window(patches: PatchSet) -> tuple[np.ndarray, np.ndarray] | None:
    """(centre [m], unit normal into the room) of the largest aperture, or None."""
    apertures = [k for k, e in enumerate(patches.elements) if e.kind == "aperture"]
    if not apertures:
        return None
    k = max(apertures, key=lambda e: patches.elements[e].area_m2)
    mask = (patches.element == k) & (patches.side == 1)
    centre = np.average(patches.centroid_m[mask], axis=0, weights=patches.area_m2[mask])
    return centre, patches.elements[k].frame.normal.copy()


def _ray_exit_m(origin: np.ndarray, direction: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Distance from ``origin`` (inside the box) along ``direction`` to the box boundary [m]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(direction > 0, (hi - origin) / direction, (lo - origin) / direction)
    t = t[np.isfinite(t) & (direction != 0)]
    return float(t.min()) if len(t) else 0.0


def _horizontal(v: np.ndarray) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    return h / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])


def interior_camera(scene: Scene, patches: PatchSet, width_px: int, height_px: int) -> Camera:
    """Eye-level view toward the main window (or the luminaires, or the room's centre)."""
    lo, hi = patches.bounds_m
    centre = 0.5 * (lo + hi)
    eye_z = lo[2] + min(EYE_HEIGHT_M, 0.6 * (hi[2] - lo[2]))
    window = main_window(patches)
    if window is not None:
        target = window[0]
        inward = _horizontal(window[1])
        start = np.array([target[0], target[1], eye_z])
        depth = _ray_exit_m(start + 1e-6 * inward, inward, lo, hi)
        position = start + inward * 0.92 * depth
    else:
        if scene.luminaires:
            pos = [getattr(lum, "position", getattr(lum, "center", None)) for lum in scene.luminaires]
            target = np.mean(np.asarray(pos, dtype=float), axis=0)
        else:
            target = centre.copy()
        corner = lo + 0.08 * (hi - lo)
        position = np.array([corner[0], corner[1], eye_z])
        if np.linalg.norm(target[:2] - position[:2]) < 0.1 * patches.diagonal_m:
            target = centre.copy()  # luminaires right above the corner: look across the room
        target[2] = eye_z
    return Camera(
        name="interior",
        position_m=tuple(map(float, position)),
        target_m=tuple(map(float, target)),
        up=(0.0, 0.0, 1.0),
        fov_deg=70.0,
        width_px=width_px,
        height_px=height_px,
    )


def axonometric_camera(patches: PatchSet, width_px: int, height_px: int) -> Camera:
    """Cut-away parallel view from above, looking toward the main window wall."""
    lo, hi = patches.bounds_m
    centre = 0.5 * (lo + hi)
    window = main_window(patches)
    toward = -_horizontal(window[1]) if window is not None else np.array([0.0, 1.0, 0.0])
    az = np.radians(AXO_AZIMUTH_DEG)
    side = np.cross(toward, [0.0, 0.0, 1.0])
    horiz = np.cos(az) * toward + np.sin(az) * side
    el = np.radians(AXO_ELEVATION_DEG)
    look = np.cos(el) * horiz - np.sin(el) * np.array([0.0, 0.0, 1.0])  # camera -> target
    diag = patches.diagonal_m
    position = centre - 2.0 * diag * look
    aspect = width_px / height_px
    return Camera(
        name="axonometric",
        position_m=tuple(map(float, position)),
        target_m=tuple(map(float, centre)),
        up=(0.0, 0.0, 1.0),
        fov_deg=30.0,
        width_px=width_px,
        height_px=height_px,
        parallel=True,
        parallel_scale_m=0.46 * diag / min(aspect, 1.0),
    )


def plan_camera(patches: PatchSet, width_px: int, height_px: int) -> Camera:
    """Straight down, +y up in the picture, ceiling hidden; the room fills ~85 % of it."""
    lo, hi = patches.bounds_m
    centre = 0.5 * (lo + hi)
    extent = hi - lo
    aspect = width_px / height_px
    half_h = 0.5 * max(extent[1], extent[0] / aspect) / 0.85
    position = centre + np.array([0.0, 0.0, 2.0 * patches.diagonal_m])
    return Camera(
        name="plan",
        position_m=tuple(map(float, position)),
        target_m=tuple(map(float, centre)),
        up=(0.0, 1.0, 0.0),
        fov_deg=30.0,
        width_px=width_px,
        height_px=height_px,
        parallel=True,
        parallel_scale_m=float(half_h),
        hide_ceiling=True,
        plan=True,
    )


def cameras_for(scene: Scene, patches: PatchSet, size_px: tuple[int, int] = (1200, 800)) -> list[Camera]:
    """The scene's views, then (with ``render.auto_views``) interior, axonometric and plan."""
    cams = [camera_from_view(v) for v in scene.views]
    if scene.render.auto_views:
        taken = {c.name for c in cams}
        for cam in (
            interior_camera(scene, patches, *size_px),
            axonometric_camera(patches, *size_px),
            plan_camera(patches, *size_px),
        ):
            cams.append(cam if cam.name not in taken else _renamed(cam, f"auto-{cam.name}"))
    return cams


def _renamed(cam: Camera, name: str) -> Camera:
    from dataclasses import replace

    return replace(cam, name=name)
