"""Tone map and colour range (engine.render.tonemap)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.render.tonemap import (
    LOG_DELTA_CD_M2,
    REINHARD_KEY,
    colour_range,
    grey_rgb_u8,
    log_average_cd_m2,
    reinhard,
    srgb_encode,
)


def test_log_average_is_the_weighted_geometric_mean():
    # exp(Σ w ln(δ + L) / Σ w): for L = (10, 1000) with weights (3, 1):
    # exp((3 ln 10 + ln 1000) / 4) = exp(6 ln 10 / 4) = 10^1.5 (δ negligible, rtol 1e-4)
    assert_allclose(log_average_cd_m2([10.0, 1000.0], [3.0, 1.0]), 10**1.5, rtol=1e-4)
    assert_allclose(log_average_cd_m2([0.0, 0.0]), LOG_DELTA_CD_M2, rtol=1e-12)


def test_reinhard_closed_form():
    # Reinhard et al. (2002) eq. 4 at L = L̄_w: L_s = a = 0.18; with L_white = 8 (the cap):
    # L_d = 0.18 (1 + 0.18 / 64) / 1.18
    lum = np.array([50.0, 50.0 * 8 / REINHARD_KEY * 2])  # second value beyond the white cap
    out = reinhard(lum, log_average=50.0)
    assert_allclose(out[0], 0.18 * (1 + 0.18 / 64) / 1.18, rtol=1e-12)
    assert out[1] == 1.0


def test_reinhard_monotonic_and_white_point():
    lum = np.geomspace(0.01, 1e4, 50)
    out = reinhard(lum, log_average_cd_m2(lum))
    assert np.all(np.diff(out) >= 0) and out[0] > 0
    # the brightest value is L_white (below the cap): it maps exactly to 1
    small = np.array([1.0, 2.0, 4.0])
    assert_allclose(reinhard(small, 2.0)[-1], 1.0, rtol=1e-12)


def test_srgb_encoding_reference_points():
    # IEC 61966-2-1: 0 -> 0, 1 -> 1, linear 0.5 -> 0.735357 (1.055·0.5^(1/2.4) − 0.055),
    # the linear segment 12.92 x below 0.0031308
    assert_allclose(srgb_encode([0.0, 1.0, 0.5, 0.001]), [0, 1, 0.735357, 0.01292], atol=1e-6)
    assert grey_rgb_u8(np.array([0.0, 1.0])).tolist() == [[0, 0, 0], [255, 255, 255]]


@pytest.mark.parametrize(
    ("values", "scale", "given", "want"),
    [
        ([3.0, 7.0, 5.0], "linear", None, (3.0, 7.0)),
        ([3.0, 7.0], "linear", (0.0, 100.0), (0.0, 100.0)),
        ([0.0, 1e-6, 10.0, 1000.0], "log", None, (0.1, 1000.0)),  # 4 decades below max
        ([0.0, 5.0, 50.0], "log", None, (5.0, 50.0)),
        ([2.0, 2.0], "linear", None, (2.0, 3.0)),
        ([], "log", None, (0.1, 1.0)),
        ([1.0], "log", (0.0, 100.0), (0.01, 100.0)),
    ],
)
def test_colour_range(values, scale, given, want):
    assert_allclose(colour_range(np.array(values), scale, given), want, rtol=1e-12)
