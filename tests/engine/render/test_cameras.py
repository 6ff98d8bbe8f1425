"""Automatic and scene cameras (engine.render.cameras)."""

import numpy as np
from numpy.testing import assert_allclose

from engine.patches import build_patches
from engine.render.cameras import EYE_HEIGHT_M, cameras_for, main_window

from .synthetic import box_scene

VIEW = {
    "name": "plan",
    "position": [1, 4, 1.5],
    "target": [2, 0, 1.5],
    "fov_deg": 50,
    "width_px": 320,
    "height_px": 200,
}


def test_main_window_is_the_largest_aperture():
    patches = build_patches(box_scene(), 0.5)
    centre, normal = main_window(patches)
    assert_allclose(centre, [2.0, 0.0, 1.65], atol=1e-9)
    assert_allclose(normal, [0, 1, 0], atol=1e-12)  # faces into the room (north)


def test_auto_views():
    scene = box_scene()
    patches = build_patches(scene, 0.5)
    cams = {c.name: c for c in cameras_for(scene, patches, (300, 200))}
    assert set(cams) == {"interior", "axonometric", "plan"}
    lo, hi = patches.bounds_m
    interior = cams["interior"]
    pos = np.array(interior.position_m)
    assert np.all(pos > lo) and np.all(pos < hi)  # inside the room
    assert_allclose(pos[2], EYE_HEIGHT_M, atol=1e-12)
    assert_allclose(interior.target_m, [2.0, 0.0, 1.65], atol=1e-9)  # the window's centre
    axo = cams["axonometric"]
    assert axo.parallel and not axo.hide_ceiling
    assert axo.position_m[2] > hi[2] and axo.position_m[1] > hi[1]  # above, window-opposite side
    plan = cams["plan"]
    assert plan.parallel and plan.hide_ceiling and plan.plan
    look = np.subtract(plan.target_m, plan.position_m)
    assert_allclose(look / np.linalg.norm(look), [0, 0, -1], atol=1e-12)
    assert plan.up == (0.0, 1.0, 0.0)  # north (+y) up in the picture
    # the room (4 × 5 m) fits in the picture's height 2 × parallel_scale
    assert 2 * plan.parallel_scale_m > 5.0


def test_scene_views_come_first_and_names_stay_unique():
    scene = box_scene(views=[VIEW])
    patches = build_patches(scene, 0.5)
    cams = cameras_for(scene, patches)
    assert [c.name for c in cams] == ["plan", "interior", "axonometric", "auto-plan"]
    assert cams[0].fov_deg == 50 and (cams[0].width_px, cams[0].height_px) == (320, 200)
    assert not cams[0].parallel
    off = box_scene(views=[VIEW], render={"auto_views": False})
    assert [c.name for c in cameras_for(off, patches)] == ["plan"]


def test_interior_camera_of_a_room_without_apertures_looks_level_at_the_luminaires():
    """examples/office.json has ceiling panels and no windows: the eye stands in a corner
    at eye height and looks level toward the panels' centroid in plan."""
    import json
    from pathlib import Path

    from engine.scene import Scene

    doc = json.loads((Path(__file__).resolve().parents[3] / "examples" / "office.json").read_text())
    scene = Scene.model_validate(doc)
    patches = build_patches(scene, 0.5)
    assert main_window(patches) is None
    (cam,) = [c for c in cameras_for(scene, patches, (300, 200)) if c.name == "interior"]
    lo, hi = patches.bounds_m
    pos = np.array(cam.position_m)
    assert np.all(pos > lo) and np.all(pos < hi)
    assert_allclose(pos[:2], lo[:2] + 0.08 * (hi[:2] - lo[:2]), atol=1e-12)  # the low corner
    centroid = np.mean([lum.center for lum in scene.luminaires], axis=0)
    assert_allclose(cam.target_m[:2], centroid[:2], atol=1e-12)
    assert_allclose([pos[2], cam.target_m[2]], [EYE_HEIGHT_M, EYE_HEIGHT_M], atol=1e-12)  # level


def test_interior_camera_of_a_bare_box_looks_at_its_centre():
    scene = box_scene(luminaires=[])
    doc = scene.model_dump()
    doc["surfaces"] = [{**s, "apertures": []} for s in doc["surfaces"]]
    from engine.scene import Scene

    bare = Scene.model_validate(doc)
    patches = build_patches(bare, 0.5)
    (cam,) = [c for c in cameras_for(bare, patches, (300, 200)) if c.name == "interior"]
    assert_allclose(cam.target_m, [2.0, 2.5, EYE_HEIGHT_M], atol=1e-9)
