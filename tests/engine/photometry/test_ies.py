"""IES LM-63 reader and writer against analytic test files (tests/data/photometry/generate.py)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.errors import PhotometryError
from engine.photometry import parse_ies, read_ies, write_ies
from engine.photometry.ies import FOOT_M

from .builders import cosd, ies_text, read_text, sind


# Closed-form fluxes of the analytic files: isotropic 4πI₀, Lambertian πI₀, cosⁿ 2πI₀/(n+1).
@pytest.mark.parametrize(
    ("name", "expected_lm"),
    [
        ("isotropic_c_2002.ies", 4 * np.pi * 100),
        ("lambertian_c_1986.ies", 1000.0),
        ("cos4_c_1995.ies", 2 * np.pi * 500 / 5),
        ("asym_c_2019.ies", 300 * np.pi),
        ("lambertian_b.ies", 400 * np.pi),
        ("lambertian_a.ies", 400 * np.pi),
    ],
)
def test_flux_of_analytic_files(name, expected_lm):
    dist = read_ies(read_text(name))
    assert_allclose(dist.total_flux_lm(), expected_lm, rtol=5e-3)


@pytest.mark.parametrize(
    ("name", "version"),
    [
        ("isotropic_c_2002.ies", "2002"),
        ("lambertian_c_1986.ies", "1986"),
        ("cos4_c_1995.ies", "1995"),
        ("asym_c_2019.ies", "2019"),
    ],
)
def test_versions(name, version):
    assert parse_ies(read_text(name)).version == version


def test_1986_file_candela_multiplier_feet_and_round_opening():
    # Stored values are 2 I₀ cos γ with multiplier 0.5; width = length = −1 ft: round.
    dist = read_ies(read_text("lambertian_c_1986.ies"))
    g = np.array([0.0, 30.0, 60.0])
    assert_allclose(dist.intensity_cd(123.0, g), 1000 / np.pi * cosd(g), rtol=1e-6)
    assert dist.opening.shape == "round"
    assert_allclose(dist.opening.length_m, FOOT_M, rtol=1e-12)
    assert_allclose(dist.light_output_ratio(), 1.0, rtol=5e-3)
    assert dist.input_power_w == 12.0
    assert_allclose(dist.efficacy_lm_w(), 1000 / 12, rtol=5e-3)


def test_keywords_and_more():
    f = parse_ies(read_text("cos4_c_1995.ies"))
    assert f.keywords["TEST"] == "cos^4\nsecond line"


def test_asymmetric_values_between_nodes():
    # I = 300 cos γ (1 + 0.5 cos C + 0.3 sin C). Linear interpolation error bound h²/8·|f''|:
    # in C (15°) 0.0086·0.583 / min f 0.417 = 1.2 %, in γ (5°) 0.1 %: allow 1.5 %.
    dist = read_ies(read_text("asym_c_2019.ies"))
    rng = np.random.default_rng(1)
    c, g = rng.uniform(0, 360, 500), rng.uniform(0, 85, 500)
    expected = 300 * cosd(g) * (1 + 0.5 * cosd(c) + 0.3 * sind(c))
    assert_allclose(dist.intensity_cd(c, g), expected, rtol=1.5e-2)


def test_absolute_and_relative_photometry_give_the_same_candela():
    # LM-63: candela values are for the rated lamps; −1 marks absolute photometry. Both
    # read to the same [cd]; only the relative file knows its lamp flux (LOR defined).
    v, h = np.arange(0, 91, 5.0), [0.0]
    cd = 800 * cosd(v)[None, :]
    absolute = read_ies(ies_text(v, h, cd, lumens=-1))
    relative = read_ies(ies_text(v, h, cd, lumens=2600))
    assert_allclose(relative.table_cd, absolute.table_cd, rtol=1e-12)
    assert absolute.lamp_flux_lm is None and absolute.light_output_ratio() is None
    assert_allclose(relative.light_output_ratio(), 800 * np.pi / 2600, rtol=5e-3)


def test_ballast_factor_and_1986_ballast_lamp_factor():
    v, h, cd = np.arange(0, 91, 5.0), [0.0], np.full((1, 19), 100.0)
    assert_allclose(read_ies(ies_text(v, h, cd, ballast=0.9)).table_cd, 90.0)
    # 1986/1991: the second field is the ballast-lamp photometric factor (applied);
    # from 1995 on it is "future use" (ignored).
    old = read_ies(ies_text(v, h, cd, ballast=0.9, second=0.5, header="IESNA91"))
    new = read_ies(ies_text(v, h, cd, ballast=0.9, second=0.5))
    assert_allclose(old.table_cd, 45.0)
    assert_allclose(new.table_cd, 90.0)


def test_tilt_include_is_parsed():
    v, h, cd = np.arange(0, 91, 45.0), [0.0], np.full((1, 3), 10.0)
    text = ies_text(v, h, cd, tilt="TILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.7")
    dist = read_ies(text)
    assert dist.tilt.geometry == 1
    assert_allclose(dist.tilt.factor(67.5), 0.8, rtol=1e-12)
    assert_allclose(dist.table_cd, 10.0)


def test_type_b_axis_convention():
    # Type B, polar axis C90: d = cos V (sin H x₀ + cos H n) + sin V y₀. A source bright
    # towards +H (I = 100 + 50 sin H) is bright towards C0 in the C-γ table.
    v = np.arange(-90, 91, 5.0)
    h = np.arange(-90, 91, 5.0)
    cd = (100 + 50 * sind(h))[:, None] * np.ones((1, v.size))
    dist = read_ies(ies_text(v, h, cd, ptype=2))
    assert_allclose(dist.intensity_cd(0.0, 30.0), 125.0, rtol=1e-3)  # H = 30, V = 0
    assert_allclose(dist.intensity_cd(180.0, 30.0), 75.0, rtol=1e-3)  # H = −30
    assert_allclose(dist.intensity_cd(90.0, 40.0), 100.0, rtol=1e-3)  # H = 0, V = 40


def test_type_a_axis_convention():
    # Type A: nadir at V = −90; H clockwise from above, H = 0 along C0, so H = 90 is C270.
    v = np.arange(-90, 91, 5.0)
    h = np.arange(-180, 181, 5.0)
    cd = (100 + 50 * sind(h))[:, None] * np.ones((1, v.size))
    dist = read_ies(ies_text(v, h, cd, ptype=3))
    assert_allclose(dist.intensity_cd(270.0, 90.0), 150.0, rtol=1e-3)
    assert_allclose(dist.intensity_cd(90.0, 90.0), 50.0, rtol=1e-3)
    assert_allclose(dist.intensity_cd(0.0, 0.0), 100.0, rtol=1e-3)


def test_lambertian_type_b_matches_cos_gamma():
    dist = read_ies(read_text("lambertian_b.ies"))
    rng = np.random.default_rng(2)
    c, g = rng.uniform(0, 360, 300), rng.uniform(0, 88, 300)
    assert_allclose(dist.intensity_cd(c, g), 400 * cosd(g), rtol=1e-2, atol=0.5)


@pytest.mark.parametrize("name", ["asym_c_2019.ies", "cos4_c_1995.ies", "lambertian_c_1986.ies"])
def test_write_read_round_trip(name):
    dist = read_ies(read_text(name))
    back = read_ies(write_ies(dist))
    assert_allclose(back.table_cd, dist.table_cd, rtol=1e-6)
    assert_allclose(back.total_flux_lm(), dist.total_flux_lm(), rtol=1e-6)
    assert back.opening.shape == dist.opening.shape
    assert_allclose(back.opening.length_m, dist.opening.length_m, rtol=1e-5)


def test_tilt_file_reference_is_a_clear_error():
    text = read_text("isotropic_c_2002.ies").replace("TILT=NONE", "TILT=lamp.tlt")
    with pytest.raises(PhotometryError) as info:
        read_ies(text)
    assert info.value.line == 4 and info.value.field == "TILT"
    assert "lamp.tlt" in str(info.value)
