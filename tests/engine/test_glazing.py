"""Glazing transmittance versus incidence: constant and Radiance-style clear glass."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.glazing import (
    GLASS_REFRACTIVE_INDEX,
    fresnel_glass_transmittance,
    internal_transmissivity,
    material_transmittance,
    transmittance,
)
from engine.scene import Material

ANGLES_DEG = np.linspace(0.0, 90.0, 901)
COS = np.cos(np.radians(ANGLES_DEG))


def test_constant_is_constant():
    assert_allclose(transmittance(0.6, COS, "constant"), 0.6, rtol=0, atol=0)


@pytest.mark.parametrize("tau_n", [0.05, 0.3, 0.6, 0.8, 0.88, 0.9])
def test_fresnel_glass_normal_incidence_monotone_and_grazing(tau_n):
    tau = transmittance(tau_n, COS, "fresnel_glass")
    # τ at normal incidence is the material's τ as given (module docstring).
    assert_allclose(tau[0], tau_n, rtol=1e-12)
    # Monotone non-increasing with the angle of incidence, 0 at grazing incidence.
    assert np.all(np.diff(tau) <= 1e-15)
    assert_allclose(tau[-1], 0.0, atol=1e-12)  # cos 90° is 6e-17 in floating point
    assert np.all(tau >= 0.0)


def test_internal_transmissivity_matches_radiance_glass_formula():
    # Radiance reference manual, material `glass`: transmissivity tn from transmittance Tn
    # at normal incidence for n = 1.52:
    #   tn = (sqrt(.8402528435 + .0072522239 Tn²) − .9166530661) / .0036261119 / Tn
    tau_n = np.array([0.1, 0.5, 0.7, 0.86, 0.9])
    root = np.sqrt(0.8402528435 + 0.0072522239 * tau_n**2)
    radiance = (root - 0.9166530661) / 0.0036261119 / tau_n
    # The manual's 10-digit constants lose ~5 digits to cancellation at τ = 0.1, hence 1e-5.
    assert_allclose(internal_transmissivity(tau_n), radiance, rtol=1e-5)


def test_lossless_pane_closed_form():
    # A non-absorbing pane (t = 1) transmits, per polarisation, (1 − r)² Σ r^{2k} = (1−r)/(1+r)
    # (Born & Wolf's incoherent plate). Normal incidence: τ = 2n/(n² + 1).
    n = GLASS_REFRACTIVE_INDEX
    tau_lossless = 2 * n / (n * n + 1)
    assert_allclose(internal_transmissivity(tau_lossless), 1.0, rtol=1e-9)
    # At 45°: sin θt = sin 45°/1.52, Fresnel rs, rp by hand.
    ci = np.cos(np.radians(45.0))
    ct = np.sqrt(1 - (np.sin(np.radians(45.0)) / n) ** 2)
    rs = ((ci - n * ct) / (ci + n * ct)) ** 2  # 0.0967
    rp = ((ct - n * ci) / (ct + n * ci)) ** 2  # 0.0094
    expected = 0.5 * ((1 - rs) / (1 + rs) + (1 - rp) / (1 + rp))
    assert_allclose(fresnel_glass_transmittance(tau_lossless, ci), expected, rtol=1e-9)
    assert_allclose(expected, 0.9025, atol=5e-4)  # the same figure rounded by hand


def test_sign_of_cosine_is_ignored_and_zero_tau():
    assert_allclose(transmittance(0.7, -COS, "fresnel_glass"), transmittance(0.7, COS, "fresnel_glass"))
    assert_allclose(transmittance(0.0, COS, "fresnel_glass"), 0.0, atol=0)


def test_material_and_unknown_model():
    m = Material(reflectance=0.08, transmittance=0.7, transmission_model="fresnel_glass")
    assert_allclose(material_transmittance(m, [1.0])[0], 0.7, rtol=1e-12)
    with pytest.raises(ValueError):
        transmittance(0.7, COS, "frosted")
