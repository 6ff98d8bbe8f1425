"""Luminaire frame: C0 → +x, C90 → +y for aim −z; spin counter-clockwise seen from behind.

Source: the convention in engine/scene.py PhotometricLuminaire's docstring (issue 4).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.photometry import IntensityDistribution, intensity_toward_cd, luminaire_frame


def _asymmetric() -> IntensityDistribution:
    # Distinct values in the four half-planes: I(C) = 100 + 10 [C0] , 20 [C90], 30 [C180],
    # 40 [C270] at γ = 90 (linear in between), constant 100 at nadir.
    c = np.array([0.0, 90, 180, 270, 360])
    g = np.array([0.0, 90.0])
    side = np.array([110.0, 120, 130, 140, 110])
    table = np.column_stack([np.full(5, 100.0), side])
    return IntensityDistribution(c, g, table)


def test_aim_down_spin_zero_puts_c0_on_x_and_c90_on_y():
    dist = _asymmetric()
    dirs = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    got = intensity_toward_cd(dist, dirs, (0, 0, -1), 0.0)
    assert_allclose(got, [110, 120, 130, 140, 100], rtol=1e-12)


def test_spin_90_turns_c0_to_y():
    dist = _asymmetric()
    dirs = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    got = intensity_toward_cd(dist, dirs, (0, 0, -1), 90.0)
    # C0 now looks along +y, C90 along −x, C180 along −y, C270 along +x
    assert_allclose(got, [140, 110, 120, 130], rtol=1e-12)


def test_gamma_is_measured_from_the_aim():
    # Aim +x: nadir (γ = 0) along +x, the intensity there is the nadir value.
    dist = _asymmetric()
    assert_allclose(intensity_toward_cd(dist, [[1.0, 0, 0]], (1, 0, 0)), [100.0], rtol=1e-12)
    assert_allclose(intensity_toward_cd(dist, [[-1.0, 0, 0]], (1, 0, 0)), [0.0], atol=1e-12)


@pytest.mark.parametrize("aim", [(0, 0, -1), (0, 0, 1), (1, 0, 0), (0.3, -0.4, -0.866)])
@pytest.mark.parametrize("spin", [0.0, 37.0, -120.0])
def test_frame_is_orthonormal_and_keeps_c90_left_of_c0(aim, spin):
    f = luminaire_frame(aim, spin)
    assert_allclose(f @ f.T, np.eye(3), atol=1e-12)
    # C90 = C0 × nadir (for aim −z: x × (−z) = +y)
    assert_allclose(np.cross(f[0], f[2]), f[1], atol=1e-12)
    assert_allclose(f[2], np.asarray(aim) / np.linalg.norm(aim), atol=1e-12)


def test_rotating_spin_rotates_the_pattern_on_the_floor():
    # Sensor-by-sensor: the floor pattern of spin 90 at (x, y) equals spin 0 at (y, −x).
    rng = np.random.default_rng(0)
    dist = _asymmetric()
    pts = rng.uniform(-3, 3, (200, 2))
    h = 2.5

    def floor_intensity(points, spin):
        d = np.column_stack([points, np.full(len(points), -h)])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return intensity_toward_cd(dist, d, (0, 0, -1), spin)

    rotated = np.column_stack([pts[:, 1], -pts[:, 0]])
    assert_allclose(floor_intensity(pts, 90.0), floor_intensity(rotated, 0.0), rtol=1e-9)
