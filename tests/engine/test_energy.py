"""Energy conservation and the integrating-sphere result for closed rooms."""

from __future__ import annotations

import pytest

from engine.pipeline import simulate
from engine.rooms import box_surfaces
from engine.scene import load_scene
from tests.conftest import scene_dict


@pytest.mark.parametrize("rho", [0.2, 0.5, 0.8])
def test_closed_box_mean_illuminance(rho):
    # Closed enclosure of uniform reflectance ρ: every lumen is absorbed at last, so
    # Φ = (1 − ρ) Σ A_i E_i, i.e. mean E = Φ / (A_total (1 − ρ)) (the integrating-sphere
    # relation, e.g. Moon, "The Scientific Basis of Illuminating Engineering", 1936).
    flux = 3000.0
    scene = load_scene(
        scene_dict(
            box_surfaces(4.0, 5.0, 3.0),
            materials={"wall": {"reflectance": rho}},
            luminaires=[
                {
                    "name": "p",
                    "type": "lambertian_panel",
                    "center": [2, 2.5, 2.99],
                    "size_m": [0.6, 0.6],
                    "flux_lm": flux,
                }
            ],
            settings={"quality": "draft"},
        )
    )
    sol = simulate(scene)
    a = sol.patches.area_m2
    mean = float((a * sol.irradiance_lx).sum() / a.sum())
    assert mean == pytest.approx(flux / (a.sum() * (1 - rho)), rel=0.01)
    assert abs(sol.energy.balance_error) < 0.005
    assert sol.energy.escaped_lm == pytest.approx(0.0, abs=1e-6 * flux)
    assert sol.energy.emitted_lm == flux


def test_open_scene_accounts_for_escaping_light():
    # a floor alone under a point source: half the flux goes up and away; what reaches
    # the floor is absorbed or reflected away; the balance still closes
    scene = load_scene(
        scene_dict(
            [{"name": "floor", "material": "wall", "vertices": [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]]}],
            luminaires=[{"name": "p", "type": "point", "position": [2, 2, 1], "flux_lm": 1000}],
        )
    )
    sol = simulate(scene)
    e = sol.energy
    assert e.escaped_lm > 500
    assert abs(e.balance_error) < 0.005
    # the floor (ρ = 0.5) absorbs half of the direct flux it receives
    assert e.absorbed_lm == pytest.approx(0.5 * e.direct_on_surfaces_lm, rel=1e-6)
