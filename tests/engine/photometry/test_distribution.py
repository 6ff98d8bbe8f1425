"""IntensityDistribution: flux integration, interpolation, symmetry expansion, analytic sources."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.errors import PhotometryError
from engine.photometry import IntensityDistribution, cosine_power, isotropic, lambertian
from engine.photometry.distribution import expand_c_symmetry


# Closed forms: Φ = ∫∫ I sinγ dγ dC. Isotropic 4πI₀; Lambertian πI₀; cosⁿ 2πI₀/(n+1)
# (e.g. any photometry text, IES Lighting Handbook ch. "Calculation of light").
@pytest.mark.parametrize(
    ("dist", "expected_lm"),
    [
        (isotropic(100.0), 4 * np.pi * 100.0),
        (lambertian(1000.0), np.pi * 1000.0),
        (cosine_power(500.0, 4), 2 * np.pi * 500.0 / 5),
        (cosine_power(500.0, 20), 2 * np.pi * 500.0 / 21),
        (cosine_power(500.0, 0.5), 2 * np.pi * 500.0 / 1.5),
    ],
)
def test_analytic_flux(dist, expected_lm):
    assert_allclose(dist.total_flux_lm(), expected_lm, rtol=5e-3)
    assert_allclose(dist.total_flux_lm(), expected_lm, rtol=1e-4)  # the tabulation is fine


def test_flux_integrates_the_interpolant_exactly():
    # A table linear in γ on each interval: I = a + bγ on [0, π/2] with one interval.
    # ∫₀^{π/2} (a + bγ) sinγ dγ = a + b  (∫γ sinγ = sinγ − γcosγ → 1). Φ = 2π (a + b).
    a, b = 100.0, 50.0
    g = np.array([0.0, 90.0])
    table = np.vstack([[a, a + b * np.pi / 2]] * 2)
    dist = IntensityDistribution(np.array([0.0, 360.0]), g, table)
    assert_allclose(dist.total_flux_lm(), 2 * np.pi * (a + b), rtol=1e-12)


def test_zonal_flux_and_downward_fraction():
    # Isotropic: half the flux below the horizontal; zone 0..60°: 2π I₀ (1 − cos 60°).
    dist = isotropic(10.0)
    assert_allclose(dist.downward_flux_fraction(), 0.5, rtol=1e-12)
    assert_allclose(dist.zonal_flux_lm(0, 60), 2 * np.pi * 10 * 0.5, rtol=1e-12)


def test_lambertian_values():
    dist = lambertian(1000.0)
    g = np.array([0.0, 30.0, 60.0, 89.0, 90.0, 120.0, 180.0])
    assert_allclose(
        dist.intensity_cd(0.0, g),
        1000 * np.clip(np.cos(np.radians(g)), 0, None),
        rtol=1e-5,
        atol=1e-9,
    )


def test_bilinear_has_no_overshoot():
    # Convex combination: every interpolated value lies within the min/max of the table.
    rng = np.random.default_rng(4)
    c = np.concatenate([[0.0], np.sort(rng.uniform(1, 359, 10)), [360.0]])
    g = np.linspace(0, 180, 13)
    table = rng.uniform(0, 1000, (c.size, g.size))
    table[-1] = table[0]
    dist = IntensityDistribution(c, g, table)
    cq, gq = rng.uniform(-720, 720, 5000), rng.uniform(0, 180, 5000)
    values = dist.intensity_cd(cq, gq)
    assert values.min() >= table.min() - 1e-9
    assert values.max() <= table.max() + 1e-9
    # it reproduces the nodes and is periodic in C
    assert_allclose(dist.intensity_cd(c[:, None], g[None, :]), table, rtol=1e-12)
    assert_allclose(dist.intensity_cd(cq + 360, gq), values, rtol=1e-9)


@pytest.mark.parametrize(
    ("symmetry", "given", "f"),
    [
        ("c0_c180", np.arange(0, 181, 30.0), lambda c: 1 + 0.5 * np.cos(np.radians(c))),
        ("c90_c270", np.arange(90, 271, 30.0), lambda c: 1 + 0.5 * np.sin(np.radians(c))),
        ("quadrant", np.arange(0, 91, 15.0), lambda c: 1 + 0.5 * np.cos(2 * np.radians(c))),
        ("none", np.arange(0, 360, 30.0), lambda c: 1 + 0.5 * np.sin(np.radians(c + 20))),
    ],
)
def test_symmetry_expansion_reproduces_symmetric_functions(symmetry, given, f):
    # Each f has exactly the named symmetry; the expansion must give f on all images.
    rows = f(given)[:, None] * np.ones((1, 3))
    c, table = expand_c_symmetry(given, rows, symmetry)
    assert c[0] == 0 and c[-1] == 360
    assert_allclose(table[:, 0], f(c), rtol=1e-12)


def test_scaled_and_with_flux():
    dist = lambertian(100.0)
    assert_allclose(dist.scaled(0.8).total_flux_lm(), 0.8 * dist.total_flux_lm(), rtol=1e-12)
    assert_allclose(dist.with_flux(5000).total_flux_lm(), 5000, rtol=1e-12)
    with pytest.raises(PhotometryError):
        dist.scaled(-1)


def test_invalid_tables_are_rejected():
    with pytest.raises(PhotometryError):
        IntensityDistribution(np.array([0.0, 180.0]), np.array([0.0, 90]), np.ones((2, 2)))
    with pytest.raises(PhotometryError):
        IntensityDistribution(np.array([0.0, 360.0]), np.array([0.0, 90]), -np.ones((2, 2)))
