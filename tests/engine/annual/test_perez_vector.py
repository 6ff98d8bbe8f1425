"""Sky vectors over Tregenza and Reinhart patches (engine/annual/perez_vector.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.annual.perez_vector import (
    GROUND,
    default_nodes,
    patch_horizontal_illuminance_lx,
    patch_mean_luminance_cd_m2,
    patch_quadrature,
    perez_sky_vectors,
    precipitable_water_cm,
    tregenza_quadrature,
)
from engine.annual.weather import read_epw, sun_positions, weather_from_arrays
from engine.sky import hemisphere_quadrature, perez_relative_luminance, perez_state, reinhart_patch_index

from .test_weather import CHICAGO_EPW, needs_chicago


def test_uniform_sky_vector_gives_pi_l():
    # A uniform sky L: every patch's mean luminance is L, and the vector weighted by the
    # patches' projected solid angles (int cos Z dw, exact) gives E_h = pi L (Lambert).
    q = tregenza_quadrature()
    assert_allclose(q.solid_angle_sr.sum(), 2 * np.pi, rtol=1e-12)
    assert_allclose(q.weights_sr.sum(axis=1), q.solid_angle_sr, rtol=1e-12)
    v = patch_mean_luminance_cd_m2(lambda d: np.full(len(d), 3000.0), q)
    assert_allclose(v, 3000.0, rtol=1e-12)
    assert_allclose(np.sum(v * q.projected_solid_angle_sr), np.pi * 3000.0, rtol=1e-12)


def test_cie_overcast_horizontal_illuminance_from_the_patches():
    # L = L_z (1 + 2 cos Z)/3: E_h = (7 pi / 9) L_z (Moon & Spencer); L cos Z is a polynomial
    # of degree 2 in sin(altitude), which the patch rule integrates exactly.
    q = tregenza_quadrature(nodes=2)
    e = patch_horizontal_illuminance_lx(lambda d: 9000.0 * (1 + 2 * d[:, 2]) / 3, q)
    assert_allclose(e.sum(), 7 * np.pi / 9 * 9000.0, rtol=1e-12)


def test_precipitable_water_from_dew_point():
    # Perez et al. 1990: W = exp(0.07 T_d - 0.075); T_d = 11 C -> 2.00 cm (engine.sky's default)
    assert_allclose(precipitable_water_cm(11.0), np.exp(0.77 - 0.075), rtol=1e-12)
    assert_allclose(precipitable_water_cm(11.0), 2.0, atol=0.01)


@needs_chicago
def test_perez_hours_of_the_chicago_year():
    w = read_epw(CHICAGO_EPW)
    # a hazy February afternoon (line 1248), a clear June noon (4125), an overcast December
    # noon (8517) and a night hour (line 9), in time order
    rows = np.array([1248, 4125, 8517, 9]) - 9
    sub = weather_from_arrays(
        [str(np.datetime_as_string(t)) + "+00:00" for t in w.hour_end_utc[rows]],
        latitude_deg=w.site.latitude_deg,
        longitude_deg=w.site.longitude_deg,
        elevation_m=w.site.elevation_m,
        utc_offset_h=w.site.utc_offset_h,
        direct_normal_irradiance_w_m2=w.direct_normal_irradiance_w_m2[rows],
        diffuse_horizontal_irradiance_w_m2=w.diffuse_horizontal_irradiance_w_m2[rows],
        direct_normal_illuminance_lx=w.direct_normal_illuminance_lx[rows],
        diffuse_horizontal_illuminance_lx=w.diffuse_horizontal_illuminance_lx[rows],
        dew_point_c=w.dew_point_c[rows],
    )
    sun = sun_positions(sub)
    v = perez_sky_vectors(sub, sun, ground_reflectance=0.2)
    q = tregenza_quadrature()
    # the file's diffuse horizontal illuminances (field 19) set the levels
    assert_allclose(v.diffuse_horizontal_lx, [*w.diffuse_horizontal_illuminance_lx[rows[:3]], 0.0])
    assert w.diffuse_horizontal_illuminance_lx[4125 - 9] == 25700.0
    # patch means x projected solid angles reproduce E_dh to the in-patch variation of
    # cos Z over 12-degree bands (found 0.05 % on the clear hour, 0.43 % on the hazy one)
    e_from_vector = v.luminance_cd_m2[:, :GROUND] @ q.projected_solid_angle_sr
    assert_allclose(e_from_vector[:3], v.diffuse_horizontal_lx[:3], rtol=6e-3)
    assert v.clearness_bin[1] >= 6 and v.clearness_bin[2] <= 2  # clear June, overcast December
    assert (v.luminance_cd_m2[3] == 0).all()  # night: dark sky and ground
    # ground: rho (E_dh + E_dn sin(alt)) / pi, the June hour's E_dn = 75500 lx (field 18)
    alt = np.radians(sun.altitude_deg[1])
    assert_allclose(v.luminance_cd_m2[1, GROUND], 0.2 * (25700.0 + 75500.0 * np.sin(alt)) / np.pi, rtol=1e-12)


def clear_june_noon():
    """A clear Chicago June noon (E_dn 75,500 lx, E_dh 25,700 lx): the weather record, its
    sun, and ∫ L dω of its Perez sky [cd/m² sr] by engine.sky's sun-centred quadrature
    (independent nodes)."""
    w = weather_from_arrays(
        ["1979-06-21T13:00-06:00"],
        latitude_deg=41.98,
        longitude_deg=-87.92,
        elevation_m=201.0,
        direct_normal_illuminance_lx=[75500.0],
        diffuse_horizontal_illuminance_lx=[25700.0],
    )
    sun = sun_positions(w)
    d = sun.directions()[0]
    state = perez_state(
        sun.position(0), direct_normal_illuminance_lx=75500.0, diffuse_horizontal_illuminance_lx=25700.0
    )
    dirs, wts = hemisphere_quadrature(d, 96, 192)
    rel = perez_relative_luminance(dirs, d, state.coefficients)
    scale = 25700.0 / np.sum(wts * rel * dirs[:, 2])
    return w, sun, scale * np.sum(wts * rel)


@pytest.mark.parametrize("nodes", [4, 6, 8])
def test_patch_means_integrate_the_clear_perez_sky(nodes):
    # Clear Chicago June noon: sum over patches of mean luminance x solid angle = int L dw,
    # against engine.sky's sun-centred quadrature of the same sky (independent nodes),
    # within 0.02 % -- the circumsolar peak sits inside one 12-degree patch.
    w, sun, vault_integral = clear_june_noon()
    v = perez_sky_vectors(w, sun, nodes=nodes)
    q = tregenza_quadrature(nodes)
    assert_allclose(np.sum(v.luminance_cd_m2[0, :GROUND] * q.solid_angle_sr), vault_integral, rtol=2e-4)


@pytest.mark.parametrize("mf", [2, 3, 4])
def test_reinhart_quadrature_uniform_and_overcast(mf):
    # as at MF 1: a uniform sky gives E_h = π L and the CIE overcast (7π/9) L_z exactly
    # (Moon & Spencer), the rule being exact for polynomials in sin α
    q = patch_quadrature(mf)
    assert q.directions.shape[0] == 144 * mf * mf + 1
    assert_allclose(q.solid_angle_sr.sum(), 2 * np.pi, rtol=1e-12)
    assert_allclose(q.projected_solid_angle_sr.sum(), np.pi, rtol=1e-12)
    v = patch_mean_luminance_cd_m2(lambda d: np.full(len(d), 3000.0), q)
    assert_allclose(np.sum(v * q.projected_solid_angle_sr), np.pi * 3000.0, rtol=1e-12)
    e = patch_horizontal_illuminance_lx(lambda d: 9000.0 * (1 + 2 * d[:, 2]) / 3, q)
    assert_allclose(e.sum(), 7 * np.pi / 9 * 9000.0, rtol=1e-12)
    assert [default_nodes(m) for m in (1, 2, 3, 4)] == [6, 3, 2, 2]


@pytest.mark.parametrize("mf", [1, 2, 3, 4])
def test_any_subdivision_integrates_the_clear_perez_sky(mf):
    # the clear June noon of test_patch_means_integrate_the_clear_perez_sky at each
    # subdivision, default nodes (6, 3, 2, 2 per axis): ∫ L dω within 2e-5 of the
    # sun-centred quadrature (found 1.0e-5, 3.0e-6, 1.7e-5, 3.5e-6 for MF 1-4); the ground
    # entry is the last, as at MF 1
    w, sun, vault_integral = clear_june_noon()
    v = perez_sky_vectors(w, sun, subdivision=mf)
    assert v.subdivision == mf and v.luminance_cd_m2.shape == (1, 144 * mf * mf + 2)
    assert v.ground == 144 * mf * mf + 1
    q = patch_quadrature(mf)
    d = sun.directions()[0]
    assert_allclose(np.sum(v.luminance_cd_m2[0, : v.ground] * q.solid_angle_sr), vault_integral, rtol=2e-5)
    alt = np.radians(sun.altitude_deg[0])
    assert_allclose(
        v.luminance_cd_m2[0, v.ground], 0.2 * (25700.0 + 75500.0 * np.sin(alt)) / np.pi, rtol=1e-12
    )
    # the circumsolar peak lands in the patch that holds the sun
    assert np.argmax(v.luminance_cd_m2[0, : v.ground]) == reinhart_patch_index(d[None, :], mf)[0]


def test_perez_relative_luminance_is_the_plain_formula_bit_for_bit():
    # The sky vectors evaluate the gradation term once per distinct cos Z and the
    # indicatrix in place (engine/sky/perez.py); the numbers must be exactly those of the
    # written-out Perez et al. (1993) formula (1 + a e^{b / max(cos Z, 0.01)}) (1 + c e^{d chi}
    # + e cos^2 chi), clipped at 0 and 0 below the horizon, for several skies at once and
    # for one sky, on a patch quadrature (repeated altitudes) and on random directions
    # (some below the horizon).
    rng = np.random.default_rng(7)
    q = tregenza_quadrature().directions.reshape(-1, 3)
    loose = rng.normal(size=(400, 3))
    cases = 0
    for dirs in (q, loose / np.linalg.norm(loose, axis=1)[:, None]):
        sun = rng.normal(size=(12, 3))
        sun /= np.linalg.norm(sun, axis=1)[:, None]
        coef = tuple(rng.normal(scale=2.0, size=(12, 1)) for _ in range(5))
        one = tuple(float(x[3, 0]) for x in coef)
        cz = dirs[:, 2]
        for s_dir, k in ((sun, coef), (sun[3], one)):
            a, b, c, d, e = k
            cos_chi = np.clip(s_dir @ dirs.T, -1.0, 1.0)
            plain = (1.0 + a * np.exp(b / np.maximum(cz, 0.01))) * (
                1.0 + c * np.exp(d * np.arccos(cos_chi)) + e * cos_chi**2
            )
            expected = np.where(cz > 0, np.maximum(plain, 0.0), 0.0)
            assert np.array_equal(perez_relative_luminance(dirs, s_dir, k), expected)
            cases += (expected == 0).any() and (expected > 0).any()
    assert cases == 2  # the random directions (both skies) reach below the horizon
