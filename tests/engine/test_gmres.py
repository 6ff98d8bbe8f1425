"""The GMRES solver (the default, issue 13 "Large scenes") against a dense solve of the
same system, its stopping rule, its columns' independence and the energy balance."""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import ConvergenceError
from engine.formfactors import hemisphere_form_factors
from engine.patches import build_patches
from engine.pipeline import simulate
from engine.rays import RayTracer
from engine.rooms import box_surfaces, office
from engine.scene import load_scene
from engine.solve import ArrivalOperator, gmres_blocks, jacobi_blocks
from tests.conftest import scene_dict

# floor, ceiling and walls of different reflectance (a closed box: every ray lands)
MATERIALS = {"floor": {"reflectance": 0.2}, "ceiling": {"reflectance": 0.85}, "wall": {"reflectance": 0.6}}
SURFACES = box_surfaces(3.0, 4.0, 2.5, material={"floor": "floor", "ceiling": "ceiling"})


@pytest.fixture(scope="module")
def box():
    scene = load_scene(scene_dict(SURFACES, materials=MATERIALS, settings={"patch_size_m": 0.4}))
    patches = build_patches(scene, 0.4)
    ff = hemisphere_form_factors(patches, RayTracer(patches.vertices_m, patches.triangles), 128, 3)
    rho = np.array([scene.materials[e.material].reflectance for e in patches.elements])[patches.element]
    rng = np.random.default_rng(11)
    e0 = rng.uniform(0, 500, (patches.n_patches, 3))
    e0[:, 1] *= rng.uniform(size=patches.n_patches) < 0.05  # a few lit patches
    e0[:, 2] = 0.0  # no light: zero exitance, no products
    return patches, ff, rho, e0


def dense_solution(patches, ff, rho, e0):
    k = ff.arrival_operator(patches.area_m2).toarray()
    return k, np.linalg.solve(np.eye(len(rho)) - rho[:, None] * k, rho[:, None] * e0)


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_gmres_meets_its_residual_against_a_dense_solve(box, tol):
    patches, ff, rho, e0 = box
    k, dense = dense_solution(patches, ff, rho, e0)
    op = ArrivalOperator(ff.matrix, patches.area_m2)
    b = rho[:, None] * e0
    got = gmres_blocks(op, rho, b, tol, 10_000)
    inv_norm = np.linalg.norm(np.linalg.inv(np.eye(len(rho)) - rho[:, None] * k), 2)
    for c, res in enumerate(got):
        x = res.exitance_lm_m2
        if c == 2:
            assert res.iterations == 0 and not x.any()
            continue
        # the stopping rule: the true relative residual, recomputed with the formed K
        true = np.linalg.norm(b[:, c] - (x - rho * (k @ x))) / np.linalg.norm(b[:, c])
        assert true <= tol
        assert res.residual == pytest.approx(true, rel=1e-6, abs=1e-15)
        # x − x* = A⁻¹ r, so the error is at most ‖A⁻¹‖₂ ‖b‖ tol (against the dense solve)
        assert np.linalg.norm(x - dense[:, c]) <= inv_norm * np.linalg.norm(b[:, c]) * tol
        # K B returned with it is K B
        np.testing.assert_allclose(res.irradiance_lx, k @ x, rtol=1e-12, atol=1e-12 * np.abs(k @ x).max())


def test_gmres_columns_are_their_own_solves_and_need_fewer_products_than_jacobi(box):
    patches, ff, rho, e0 = box
    op = ArrivalOperator(ff.matrix, patches.area_m2)
    b = rho[:, None] * e0
    block = gmres_blocks(op, rho, b, 1e-8, 10_000)
    for c in range(2):
        alone = gmres_blocks(op, rho, b[:, c : c + 1], 1e-8, 10_000)[0]
        np.testing.assert_array_equal(block[c].exitance_lm_m2, alone.exitance_lm_m2)
        assert block[c].iterations == alone.iterations
    jac = jacobi_blocks(op, rho, b, 1e-8, 10_000)
    for c in range(2):
        assert block[c].iterations < jac[c].iterations


def test_gmres_restarts_and_still_converges(box):
    patches, ff, rho, e0 = box
    _, dense = dense_solution(patches, ff, rho, e0[:, :1])
    op = ArrivalOperator(ff.matrix, patches.area_m2)
    got = gmres_blocks(op, rho, rho[:, None] * e0[:, :1], 1e-10, 10_000, restart=3)[0]
    assert got.iterations > 3 and got.residual <= 1e-10
    np.testing.assert_allclose(got.exitance_lm_m2, dense[:, 0], rtol=1e-7)


def test_gmres_iteration_limit_raises(box):
    patches, ff, rho, e0 = box
    op = ArrivalOperator(ff.matrix, patches.area_m2)
    with pytest.raises(ConvergenceError) as err:
        gmres_blocks(op, rho, rho[:, None] * e0[:, :1], 1e-12, 2)
    assert err.value.iterations == 2


def test_closed_box_energy_balance_and_jacobi_agreement():
    # a panel in the closed box: all flux is absorbed (balance error ~ 0), and GMRES and
    # Jacobi give the same sensors within what their common tolerance allows
    lum = [
        {
            "name": "panel",
            "type": "lambertian_panel",
            "center": [1.5, 2.0, 2.45],
            "size_m": [0.6, 0.6],
            "flux_lm": 3000,
        }
    ]
    doc = scene_dict(SURFACES, materials=MATERIALS, luminaires=lum, settings={"patch_size_m": 0.3})
    doc["sensors"] = [{"name": "wp", "type": "grid", "surface": "floor", "height_m": 0.8, "spacing_m": 0.5}]
    runs = {}
    for solver in ("gmres", "jacobi"):
        doc["settings"]["solver"] = solver
        runs[solver] = simulate(load_scene(doc))
    g, j = runs["gmres"], runs["jacobi"]
    assert g.solve.solver == "gmres" and g.solve.residual <= 1e-6
    assert abs(g.energy.balance_error) < 5e-3
    assert g.energy.escaped_lm == pytest.approx(0.0, abs=1e-9 * g.energy.emitted_lm)
    np.testing.assert_allclose(g.sensors[0].illuminance_lx, j.sensors[0].illuminance_lx, rtol=1e-5)
    # the reflected irradiance from GMRES's kept products is K B
    np.testing.assert_allclose(g.irradiance_lx, j.irradiance_lx, rtol=1e-5)


def test_default_solver_is_gmres_on_the_office():
    doc = office(quality="draft")
    sol = simulate(load_scene(doc))
    assert sol.settings.solver == "gmres" and sol.solve.residual <= sol.settings.tolerance
