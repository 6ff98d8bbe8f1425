"""Direct light from luminaires against the photometric laws."""

from __future__ import annotations

import numpy as np
import pytest

from engine.pipeline import simulate
from engine.rooms import box_surfaces
from engine.scene import load_scene
from tests.conftest import scene_dict

BLACK = {"wall": {"reflectance": 0.0}}


def floor_points(offsets, z=0.0):
    return [[2.0 + dx, 2.5 + dy, z] for dx, dy in offsets]


def test_point_source_inverse_square_cosine_cubed():
    # E = I cos³θ / h² on a horizontal plane (inverse-square law with incidence cosine)
    intensity, h = 1000.0, 2.5
    offsets = [(0, 0), (0.5, 0), (1.0, 1.0), (-1.5, 0.7), (1.9, -2.3)]
    scene = load_scene(
        scene_dict(
            box_surfaces(4.0, 5.0, 3.0),
            materials=BLACK,
            luminaires=[{"name": "p", "type": "point", "position": [2.0, 2.5, h], "intensity_cd": intensity}],
            sensors=[{"name": "floor", "type": "points", "points": floor_points(offsets)}],
        )
    )
    e = simulate(scene).sensors[0].illuminance_lx
    r = np.hypot(*np.asarray(offsets).T)
    cos = h / np.hypot(r, h)
    np.testing.assert_allclose(e, intensity * cos**3 / h**2, rtol=5e-3)


def test_point_source_flux_form_gives_same_intensity():
    # I = Φ / 4π for an isotropic source
    common = dict(materials=BLACK, sensors=[{"name": "s", "type": "points", "points": [[2, 2.5, 0]]}])
    a = load_scene(
        scene_dict(
            box_surfaces(4, 5, 3),
            luminaires=[{"name": "p", "type": "point", "position": [2, 2.5, 2], "flux_lm": 4 * np.pi * 100}],
            **common,
        )
    )
    b = load_scene(
        scene_dict(
            box_surfaces(4, 5, 3),
            luminaires=[{"name": "p", "type": "point", "position": [2, 2.5, 2], "intensity_cd": 100}],
            **common,
        )
    )
    assert simulate(a).sensors[0].illuminance_lx[0] == pytest.approx(
        simulate(b).sensors[0].illuminance_lx[0], rel=1e-12
    )


def corner_ff(a, b, c):
    """Differential element parallel to an a × b rectangle, below one corner at distance c
    (Howell's catalogue, case B-3)."""
    x, y = a / c, b / c
    return (
        x / np.sqrt(1 + x * x) * np.arctan(y / np.sqrt(1 + x * x))
        + y / np.sqrt(1 + y * y) * np.arctan(x / np.sqrt(1 + y * y))
    ) / (2 * np.pi)


def test_lambertian_panel_below_centre_and_off_axis():
    # E = (Φ / A) F with F from the corner formula, superposed over four sub-rectangles
    flux, size, z_panel = 3000.0, (0.6, 1.2), 2.9
    pts = [(2.0, 2.5), (2.2, 2.1), (3.1, 4.0)]
    scene = load_scene(
        scene_dict(
            box_surfaces(4.0, 5.0, 3.0),
            materials=BLACK,
            luminaires=[
                {
                    "name": "panel",
                    "type": "lambertian_panel",
                    "center": [2.0, 2.5, z_panel],
                    "size_m": list(size),
                    "flux_lm": flux,
                }
            ],
            sensors=[{"name": "s", "type": "points", "points": [[x, y, 0.0] for x, y in pts]}],
        )
    )
    e = simulate(scene).sensors[0].illuminance_lx
    x0, x1 = 2.0 - size[0] / 2, 2.0 + size[0] / 2
    y0, y1 = 2.5 - size[1] / 2, 2.5 + size[1] / 2

    def ff_rect(px, py):
        # signed superposition of corner rectangles
        f = 0.0
        for xa, sx in ((x1, 1), (x0, -1)):
            for ya, sy in ((y1, 1), (y0, -1)):
                dx, dy = xa - px, ya - py
                f += sx * sy * np.sign(dx) * np.sign(dy) * corner_ff(abs(dx), abs(dy), z_panel)
        return f

    expected = [flux / (size[0] * size[1]) * ff_rect(x, y) for x, y in pts]
    np.testing.assert_allclose(e, expected, rtol=5e-3)


def test_panel_is_one_sided_and_luminaires_do_not_block():
    scene = load_scene(
        scene_dict(
            box_surfaces(4.0, 5.0, 3.0),
            materials=BLACK,
            luminaires=[
                {
                    "name": "down",
                    "type": "lambertian_panel",
                    "center": [2, 2.5, 1.5],
                    "size_m": [0.5, 0.5],
                    "flux_lm": 1000,
                },
                {"name": "above", "type": "point", "position": [2, 2.5, 2.5], "intensity_cd": 10},
            ],
            sensors=[{"name": "s", "type": "points", "points": [[2, 2.5, 2.0]], "normals": [[0, 0, -1]]}],
        )
    )
    # facing down at 2 m, the sensor sees only the back of the panel below it: nothing
    assert simulate(scene).sensors[0].illuminance_lx[0] == pytest.approx(0.0, abs=1e-9)
    up = scene.model_copy(
        update={
            "sensors": [
                load_scene(
                    scene_dict(
                        box_surfaces(4, 5, 3),
                        sensors=[{"name": "s", "type": "points", "points": [[2, 2.5, 2.0]]}],
                    )
                ).sensors[0]
            ]
        }
    )
    # facing up it gets the point source 0.5 m above, unblocked by the panel below: I / d²
    assert simulate(up).sensors[0].illuminance_lx[0] == pytest.approx(10 / 0.25, rel=1e-9)


def test_a_surface_casts_an_exact_shadow():
    # a 1 × 1 m opaque shade between the source and a sensor removes all its direct light
    shade = {
        "name": "shade",
        "material": "wall",
        "two_sided": True,
        "vertices": [[1.5, 2.0, 1.5], [2.5, 2.0, 1.5], [2.5, 3.0, 1.5], [1.5, 3.0, 1.5]],
    }
    scene = load_scene(
        scene_dict(
            [*box_surfaces(4.0, 5.0, 3.0), shade],
            materials=BLACK,
            luminaires=[{"name": "p", "type": "point", "position": [2.0, 2.5, 2.5], "intensity_cd": 500}],
            sensors=[{"name": "s", "type": "points", "points": [[2.0, 2.5, 0.0], [3.5, 4.5, 0.0]]}],
        )
    )
    e = simulate(scene).sensors[0].illuminance_lx
    assert e[0] == 0.0
    d = np.array([1.5, 2.0, -2.5])
    assert e[1] == pytest.approx(500 * 2.5 / np.linalg.norm(d) ** 3, rel=1e-9)
