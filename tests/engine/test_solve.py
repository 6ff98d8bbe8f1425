"""Every solver against a dense solve of the same system, and determinism."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from engine.errors import ConvergenceError
from engine.formfactors import hemisphere_form_factors
from engine.patches import build_patches
from engine.pipeline import simulate
from engine.rays import RayTracer
from engine.rooms import box_surfaces, office
from engine.scene import load_scene
from engine.solve import solve_radiosity
from tests.conftest import scene_dict


@pytest.fixture(scope="module")
def system():
    scene = load_scene(scene_dict(box_surfaces(3.0, 4.0, 2.5), settings={"patch_size_m": 0.5}))
    patches = build_patches(scene, 0.5)
    ff = hemisphere_form_factors(patches, RayTracer(patches.vertices_m, patches.triangles), 256, 0)
    rng = np.random.default_rng(7)
    rho = rng.uniform(0.1, 0.85, patches.n_patches)
    e0 = rng.uniform(0, 500, patches.n_patches)
    return patches, ff.arrival_operator(patches.area_m2), rho, e0


@pytest.mark.parametrize("solver", ["jacobi", "gauss_seidel", "southwell", "direct", "gmres"])
def test_solvers_agree_with_dense_solve(system, solver):
    patches, k, rho, e0 = system
    dense = np.linalg.solve(np.eye(len(rho)) - rho[:, None] * k.toarray(), rho * e0)
    got = solve_radiosity(k, rho, e0, area_m2=patches.area_m2, solver=solver, tolerance=1e-10)
    np.testing.assert_allclose(got.exitance_lm_m2, dense, rtol=1e-6)
    assert got.residual <= 1e-10
    assert got.iterations >= 1


def test_gauss_seidel_needs_fewer_sweeps_than_jacobi(system):
    patches, k, rho, e0 = system
    j = solve_radiosity(k, rho, e0, area_m2=patches.area_m2, solver="jacobi", tolerance=1e-10)
    g = solve_radiosity(k, rho, e0, area_m2=patches.area_m2, solver="gauss_seidel", tolerance=1e-10)
    assert g.iterations < j.iterations


def test_iteration_limit_raises_convergence_error(system):
    patches, k, rho, e0 = system
    with pytest.raises(ConvergenceError) as err:
        solve_radiosity(
            k, rho, e0, area_m2=patches.area_m2, solver="jacobi", tolerance=1e-12, max_iterations=2
        )
    assert err.value.iterations == 2


def _draft_office(seed: int):
    doc = office(quality="draft")
    doc["settings"]["seed"] = seed
    return load_scene(doc)


def test_same_seed_gives_identical_numbers():
    a = simulate(_draft_office(3))
    b = simulate(_draft_office(3))
    for sa, sb in zip(a.sensors, b.sensors, strict=True):
        np.testing.assert_array_equal(sa.illuminance_lx, sb.illuminance_lx)
    np.testing.assert_array_equal(a.exitance_lm_m2, b.exitance_lm_m2)


def test_other_seed_differs_within_reported_noise():
    a = simulate(_draft_office(0)).sensors[0]
    b = simulate(_draft_office(1)).sensors[0]
    assert not np.array_equal(a.illuminance_lx, b.illuminance_lx)
    # the difference of two independent estimates has σ = √(σa² + σb²); allow 4σ, plus
    # 1 % for the radiosity solution's own noise that the gather noise does not include
    sigma = np.hypot(a.noise_lx, b.noise_lx)
    assert np.all(np.abs(a.illuminance_lx - b.illuminance_lx) <= 4 * sigma + 0.01 * a.illuminance_lx)


def test_southwell_reports_unshot_flux_shot_and_converging_exitance(system):
    """Progressive refinement (Cohen et al. 1988): the fraction of unshot flux shot never
    falls and reaches 1 − tolerance-sized; the intermediate exitances handed out approach
    the dense solution monotonically in the max norm, ending on it (rtol 1e-6)."""
    patches, k, rho, e0 = system
    dense = np.linalg.solve(np.eye(len(rho)) - rho[:, None] * k.toarray(), rho * e0)
    stages, fractions, snapshots = [], [], []
    got = solve_radiosity(
        k, rho, e0, area_m2=patches.area_m2, solver="southwell", tolerance=1e-8,
        progress=lambda stage, f: (stages.append(stage), fractions.append(f)),
        on_exitance=lambda f, b: snapshots.append((f, b)),
    )  # fmt: skip
    assert set(stages) == {"solve"}
    assert len(fractions) >= 10  # every 5 % of the unshot flux, and once at the end
    assert np.all(np.diff(fractions) >= 0), fractions
    assert fractions[0] >= 0.05 and fractions[-1] > 1 - 1e-6
    assert [f for f, _ in snapshots] == pytest.approx(fractions)
    errors = [np.abs(b - dense).max() / dense.max() for _, b in snapshots]
    assert np.all(np.diff(errors) <= 1e-12), errors  # B only grows towards the answer
    assert errors[0] > 0.01 and errors[-1] < 1e-6
    np.testing.assert_allclose(snapshots[-1][1], got.exitance_lm_m2)


def test_jacobi_columns_takes_each_columns_own_steps():
    """Several source groups solved in one block of Jacobi sweeps give each group exactly
    the answer (and iteration count) of its own solve: a converged column stops, so a
    slower neighbour cannot move it (the daylight factor must not change when a lamp is
    added: docs/design.md)."""
    from engine.solve import jacobi, jacobi_columns, system_matrix

    rng = np.random.default_rng(3)
    n = 300
    k = sp.random(n, n, density=0.05, random_state=4, format="csr")
    k = (sp.diags(0.95 / np.asarray(k.sum(axis=1)).ravel()) @ k).tocsr()
    rho = rng.uniform(0.1, 0.8, n)
    a = system_matrix(k, rho)
    rhs = np.stack([rho * rng.uniform(0, 100, n) * (rng.uniform(size=n) < f) for f in (1.0, 0.05)], axis=1)
    rhs = np.column_stack([rhs, np.zeros(n)])  # an unlit group
    block = jacobi_columns(a, rhs, 1e-8, 10_000)
    for j in range(2):
        alone = jacobi(a, rhs[:, j], 1e-8, 10_000)
        assert block[j].iterations == alone.iterations
        np.testing.assert_array_equal(block[j].exitance_lm_m2, alone.exitance_lm_m2)
    assert block[0].iterations != block[1].iterations  # the columns did stop apart
    assert block[2].iterations == 0 and not block[2].exitance_lm_m2.any()
