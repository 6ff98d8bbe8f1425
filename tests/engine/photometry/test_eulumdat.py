"""EULUMDAT reader and writer; IES ↔ LDT agreement."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.photometry import parse_ldt, read_ies, read_ldt, write_ies, write_ldt

from .builders import cosd, ldt_text, read_text, sind


def test_lambertian_isym1_flux_and_metadata():
    # I = (1000/π) cos γ cd/klm with 2000 lm of lamps: Φ = 2000 lm, LOR = 1 (closed form).
    dist = read_ldt(read_text("lambertian_isym1.ldt"))
    assert_allclose(dist.total_flux_lm(), 2000.0, rtol=5e-3)
    assert_allclose(dist.light_output_ratio(), 1.0, rtol=5e-3)
    assert_allclose(dist.intensity_cd(77.0, 0.0), 2000 / np.pi, rtol=1e-6)
    assert dist.input_power_w == 20.0
    assert dist.opening.shape == "round" and dist.opening.length_m == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("isym", "stored", "f"),
    [
        (0, lambda c: c < 360, lambda c: 1 + 0.5 * cosd(c) + 0.3 * sind(c)),
        (2, lambda c: c <= 180, lambda c: 1 + 0.5 * cosd(c)),
        (3, lambda c: (c >= 90) & (c <= 270), lambda c: 1 + 0.5 * sind(c)),
        (4, lambda c: c <= 90, lambda c: 1 + 0.5 * cosd(2 * c)),
    ],
)
def test_symmetry_indicators(isym, stored, f):
    # Each f(C) has exactly the symmetry the indicator names; I = 100 f(C) cos γ cd/klm,
    # 1500 lm lamps. Expanded values must equal the formula on every C plane.
    c = np.arange(0, 360, 15.0)
    g = np.arange(0, 91, 10.0)
    values = 100 * f(c[stored(c)])[:, None] * cosd(g)[None, :]
    dist = read_ldt(ldt_text(isym, c, g, values, flux_lm=1500))
    expected = 1.5 * 100 * f(dist.c_angles_deg)[:, None] * cosd(g)[None, :]
    assert_allclose(dist.table_cd, expected, rtol=1e-7, atol=1e-9)  # 9 digits in the text


def test_conversion_factor_and_decimal_comma():
    c, g = np.array([0.0]), np.array([0.0, 90.0])
    text = ldt_text(1, c, g, [[100, 50]], flux_lm=2000, conversion=0.5)
    text = text.replace("\n100\n50\n", "\n100,0\n50,0\n")
    dist = read_ldt(text)
    assert_allclose(dist.intensity_cd(0, [0.0, 90.0]), [100.0, 50.0], rtol=1e-12)


def test_ldt_relative_equals_ies_absolute():
    # cd/klm × Φ_lamps / 1000 [cd] (EULUMDAT) against the same candela as IES −1.
    ies = read_ies(read_text("asym_c_2019.ies"))
    ldt = read_ldt(read_text("asym_isym0.ldt"))
    assert_allclose(ldt.table_cd, ies.table_cd, rtol=1e-5)
    assert_allclose(ldt.c_angles_deg, ies.c_angles_deg)


def test_ies_and_ldt_of_the_same_distribution_agree_everywhere():
    # Issue 4: the IES and EULUMDAT files of one distribution give the same I(C, γ)
    # within 1 % and the same flux within 0.5 %.
    ies = read_ies(read_text("asym_c_2019.ies"))
    ldt = read_ldt(read_text("asym_isym0.ldt"))
    rng = np.random.default_rng(3)
    c, g = rng.uniform(-360, 720, 2000), rng.uniform(0, 90, 2000)
    assert_allclose(ldt.intensity_cd(c, g), ies.intensity_cd(c, g), rtol=1e-2, atol=1e-6)
    assert_allclose(ldt.total_flux_lm(), ies.total_flux_lm(), rtol=5e-3)
    assert_allclose(ldt.total_flux_lm(), 300 * np.pi, rtol=5e-3)
    assert ldt.opening == ies.opening


@pytest.mark.parametrize("name", ["asym_isym0.ldt", "lambertian_isym1.ldt"])
def test_ldt_to_ies_to_ldt_round_trip(name):
    dist = read_ldt(read_text(name))
    via_ies = read_ies(write_ies(dist))
    back = read_ldt(write_ldt(via_ies))
    for other in (via_ies, back):
        rng = np.random.default_rng(5)
        c, g = rng.uniform(0, 360, 500), rng.uniform(0, 180, 500)
        assert_allclose(other.intensity_cd(c, g), dist.intensity_cd(c, g), rtol=1e-5, atol=1e-6)
        assert_allclose(other.total_flux_lm(), dist.total_flux_lm(), rtol=1e-5)
        assert_allclose(other.light_output_ratio(), dist.light_output_ratio(), rtol=1e-5)
    assert parse_ldt(write_ldt(dist)).symmetry == (1 if "isym1" in name else 0)


def test_absolute_ldt_round_trip_keeps_candela():
    # An absolute-photometry distribution (no lamp flux) is written with the luminaire
    # flux as lamp flux, LOR 100 %, and reads back to the same candela.
    ies = read_ies(read_text("cos4_c_1995.ies"))
    assert ies.lamp_flux_lm is None
    back = read_ldt(write_ldt(ies))
    grid = back.intensity_cd(ies.c_angles_deg[:, None], ies.gamma_angles_deg[None, :])
    assert_allclose(grid, ies.table_cd, rtol=1e-6, atol=1e-9)
    assert_allclose(back.light_output_ratio(), 1.0, rtol=1e-6)
