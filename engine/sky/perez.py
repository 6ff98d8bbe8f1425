"""The Perez all-weather sky (Perez, Seals & Michalsky 1993) and its inputs: clearness,
brightness, luminous efficacy (Perez et al. 1990)."""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from ..sun import SunPosition, sun_position_for_sky

PEREZ_CLEARNESS_BIN_EDGES = (1.065, 1.230, 1.500, 1.950, 2.800, 4.500, 6.200)
"""Upper edges of the first seven sky-clearness bins (Perez et al. 1990/1993); bin 8 is
ε ≥ 6.2 and bin 1 starts at ε = 1."""

# Perez, Seals & Michalsky 1993, Table 1 (with the erratum, Solar Energy 51(5) 1993): for each
# of a, b, c, d, e and each clearness bin 1..8 the four coefficients (x1, x2, x3, x4) of
# x = x1 + x2 Z + Δ (x3 + x4 Z)   (Z the solar zenith angle [rad], Δ the sky brightness).
_PEREZ_1993 = {
    "a": (
        (1.3525, -0.2576, -0.2690, -1.4366),
        (-1.2219, -0.7730, 1.4148, 1.1016),
        (-1.1000, -0.2515, 0.8952, 0.0156),
        (-0.5484, -0.6654, -0.2672, 0.7117),
        (-0.6000, -0.3566, -2.5000, 2.3250),
        (-1.0156, -0.3670, 1.0078, 1.4051),
        (-1.0000, 0.0211, 0.5025, -0.5119),
        (-1.0500, 0.0289, 0.4260, 0.3590),
    ),
    "b": (
        (-0.7670, 0.0007, 1.2734, -0.1233),
        (-0.2054, 0.0367, -3.9128, 0.9156),
        (0.2782, -0.1812, -4.5000, 1.1766),
        (0.7234, -0.6219, -5.6812, 2.6297),
        (0.2937, 0.0496, -5.6812, 1.8415),
        (0.2875, -0.5328, -3.8500, 3.3750),
        (-0.3000, 0.1922, 0.7023, -1.6317),
        (-0.3250, 0.1156, 0.7781, 0.0025),
    ),
    "c": (
        (2.8000, 0.6004, 1.2375, 1.0000),
        (6.9750, 0.1774, 6.4477, -0.1239),
        (24.7219, -13.0812, -37.7000, 34.8438),
        (33.3389, -18.3000, -62.2500, 52.0781),
        (21.0000, -4.7656, -21.5906, 7.2492),
        (14.0000, -0.9999, -7.1406, 7.5469),
        (19.0000, -5.0000, 1.2438, -1.9094),
        (31.0625, -14.5000, -46.1148, 55.3750),
    ),
    "d": (
        (1.8734, 0.6297, 0.9738, 0.2809),
        (-1.5798, -0.5081, -1.7812, 0.1080),
        (-5.0000, 1.5218, 3.9229, -2.6204),
        (-3.5000, 0.0016, 1.1477, 0.1062),
        (-3.5000, -0.1554, 1.4062, 0.3988),
        (-3.4000, -0.1078, -1.0750, 1.5702),
        (-4.0000, 0.0250, 0.3844, 0.2656),
        (-7.2312, 0.4050, 13.3500, 0.6234),
    ),
    "e": (
        (0.0356, -0.1246, -0.5718, 0.9938),
        (0.2624, 0.0672, -0.2190, -0.4285),
        (-0.0156, 0.1597, 0.4199, -0.5562),
        (0.4659, -0.3296, -0.0876, -0.0329),
        (0.0032, 0.0766, -0.0656, -0.1294),
        (-0.0672, 0.4016, 0.3017, -0.4844),
        (1.0468, -0.3788, -2.4517, 1.4656),
        (1.5000, -0.6426, 1.8564, 0.5636),
    ),
}

# Perez, Ineichen, Seals, Michalsky & Stewart 1990, Table 4: luminous efficacy [lm/W] per
# clearness bin, (a, b, c, d) of
#   diffuse K = a + b W + c cos Z + d ln Δ;   direct K = max(0, a + b W + c exp(5.73 Z − 5) + d Δ)
_PEREZ_1990_DIFFUSE_EFFICACY = (
    (97.24, -0.46, 12.00, -8.91),
    (107.22, 1.15, 0.59, -3.95),
    (104.97, 2.96, -5.53, -8.77),
    (102.39, 5.59, -13.95, -13.90),
    (100.71, 5.94, -22.75, -23.74),
    (106.42, 3.83, -36.15, -28.83),
    (141.88, 1.90, -53.24, -14.03),
    (152.23, 0.35, -45.27, -7.98),
)
_PEREZ_1990_DIRECT_EFFICACY = (
    (57.20, -4.55, -2.98, 117.12),
    (98.99, -3.46, -1.21, 12.38),
    (109.83, -4.90, -1.71, -8.81),
    (110.34, -5.84, -1.99, -4.56),
    (106.36, -3.97, -1.75, -6.16),
    (107.19, -1.25, -1.51, -26.73),
    (105.75, 0.77, -1.26, -34.44),
    (101.18, 1.58, -1.10, -8.29),
)

SOLAR_CONSTANT_W_M2 = 1367.0
"""Extraterrestrial normal irradiance at the mean Sun–Earth distance [W/m²] (as Perez used)."""
DEFAULT_PRECIPITABLE_WATER_CM = 2.0
"""Atmospheric precipitable water W for the luminous efficacy model [cm] when unknown (about
what a dew point of 11 °C gives by Perez et al. 1990's W = exp(0.07 T_d − 0.075))."""
MIN_PEREZ_BRIGHTNESS = 0.01
"""Lower limit on Δ (ln Δ in the efficacy model; the limit Radiance's gendaylit uses)."""
PEREZ_MIN_COS_ZENITH = 0.01
"""cos Z floor in the Perez gradation term near the horizon (as Radiance's perezlum.cal)."""


def relative_airmass(zenith_rad) -> np.ndarray:
    """Relative optical air mass [-] by Kasten & Young (1989); zenith clipped to 90°."""
    z = np.minimum(np.asarray(zenith_rad, dtype=float), np.pi / 2)
    zdeg = np.degrees(z)
    return 1.0 / (np.cos(z) + 0.50572 * (96.07995 - zdeg) ** -1.6364)


def extraterrestrial_irradiance_w_m2(day_of_year: int | None) -> float:
    """Extraterrestrial normal irradiance [W/m²] for the day of year (Spencer 1971's
    eccentricity correction); the solar constant when the day is unknown."""
    if day_of_year is None:
        return SOLAR_CONSTANT_W_M2
    g = 2.0 * np.pi * (day_of_year - 1) / 365.0
    e0 = (
        1.000110
        + 0.034221 * np.cos(g)
        + 0.001280 * np.sin(g)
        + 0.000719 * np.cos(2 * g)
        + 0.000077 * np.sin(2 * g)
    )
    return float(SOLAR_CONSTANT_W_M2 * e0)


def perez_clearness(diffuse_horizontal_w_m2: float, direct_normal_w_m2: float, zenith_rad: float) -> float:
    """Sky clearness ε = ((D + I)/D + 1.041 Z³) / (1 + 1.041 Z³) [-] (Perez et al. 1990).

    Works equally on illuminances when used as an approximation; D must be > 0.
    """
    k = 1.041 * zenith_rad**3
    return ((diffuse_horizontal_w_m2 + direct_normal_w_m2) / diffuse_horizontal_w_m2 + k) / (1.0 + k)


def perez_brightness(diffuse_horizontal_w_m2: float, zenith_rad: float, day_of_year: int | None) -> float:
    """Sky brightness Δ = D · m / I₀ [-] (air mass m, extraterrestrial irradiance I₀)."""
    return float(
        diffuse_horizontal_w_m2 * relative_airmass(zenith_rad) / extraterrestrial_irradiance_w_m2(day_of_year)
    )


def perez_clearness_bin(epsilon: float) -> int:
    """Clearness bin 1..8 of sky clearness ε (1 = overcast, 8 = clear)."""
    return bisect.bisect_right(PEREZ_CLEARNESS_BIN_EDGES, float(epsilon)) + 1  # as searchsorted "right"


def perez_coefficients(
    epsilon: float, delta: float, zenith_rad: float
) -> tuple[float, float, float, float, float]:
    """Perez 1993 (a, b, c, d, e) for clearness ε, brightness Δ and solar zenith Z [rad].

    In bin 1 (ε < 1.065) c and d take the special forms
    c = exp[(Δ (c1 + c2 Z))^c3] − c4 and d = −exp[Δ (d1 + d2 Z)] + d3 + Δ d4.
    """
    k = perez_clearness_bin(epsilon) - 1
    z = zenith_rad

    def lin(name: str) -> float:
        x1, x2, x3, x4 = _PEREZ_1993[name][k]
        return x1 + x2 * z + delta * (x3 + x4 * z)

    a, b, e = lin("a"), lin("b"), lin("e")
    if k == 0:
        c1, c2, c3, c4 = _PEREZ_1993["c"][0]
        d1, d2, d3, d4 = _PEREZ_1993["d"][0]
        c = float(np.exp((delta * (c1 + c2 * z)) ** c3) - c4)
        d = float(-np.exp(delta * (d1 + d2 * z)) + d3 + delta * d4)
    else:
        c, d = lin("c"), lin("d")
    return (float(a), float(b), float(c), float(d), float(e))


def perez_luminous_efficacy(
    epsilon: float,
    delta: float,
    zenith_rad: float,
    precipitable_water_cm: float = DEFAULT_PRECIPITABLE_WATER_CM,
) -> tuple[float, float]:
    """(diffuse, direct) luminous efficacy [lm/W] by Perez et al. (1990), Table 4."""
    k = perez_clearness_bin(epsilon) - 1
    w = precipitable_water_cm
    ln_delta = np.log(max(delta, MIN_PEREZ_BRIGHTNESS))
    a, b, c, d = _PEREZ_1990_DIFFUSE_EFFICACY[k]
    k_diffuse = a + b * w + c * np.cos(zenith_rad) + d * ln_delta
    a, b, c, d = _PEREZ_1990_DIRECT_EFFICACY[k]
    k_direct = max(0.0, a + b * w + c * np.exp(5.73 * zenith_rad - 5.0) + d * delta)
    return float(k_diffuse), float(k_direct)


def perez_relative_luminance(
    directions: np.ndarray, sun_dir: np.ndarray, coefficients: tuple[float, ...]
) -> np.ndarray:
    """Unnormalised Perez luminance (1 + a e^{b/cos Z})(1 + c e^{dχ} + e cos²χ) [-], (m,).

    cos Z is floored at 0.01 in the gradation term (Radiance's perezlum.cal); negative values
    (possible for some coefficient sets near the horizon) are clipped to 0; 0 below the horizon.
    Several skies at once: sun_dir (h, 3), each coefficient (h, 1), directions (m, 3) ->
    (h, m).

    The gradation term depends on the direction only through cos Z, so it is evaluated once
    per distinct cos Z (a patch quadrature's nodes share a few altitudes: 48 of MF 1's 5,220
    nodes) and the indicatrix in place; the values are those of the plain expression, bit
    for bit (the same operations on the same numbers, in the same order).
    """
    a, b, c, d, e = coefficients
    dirs = np.asarray(directions, dtype=float)
    cz = dirs[..., 2]
    sun = np.asarray(sun_dir, dtype=float)
    cos_chi = np.array(np.clip(dirs @ sun if sun.ndim == 1 else sun @ dirs.T, -1.0, 1.0), dtype=float)
    distinct, where = np.unique(cz.reshape(-1), return_inverse=True)
    grad = 1.0 + np.multiply(a, np.exp(np.divide(b, np.maximum(distinct, PEREZ_MIN_COS_ZENITH))))
    out = np.arccos(cos_chi, out=np.empty_like(cos_chi))  # χ, then the indicatrix in place
    out *= d
    np.exp(out, out=out)
    out *= c
    out += 1.0
    np.square(cos_chi, out=cos_chi)
    cos_chi *= e
    out += cos_chi
    out *= np.take(grad, where.reshape(cz.shape), axis=-1)
    np.maximum(out, 0.0, out=out)
    np.copyto(out, 0.0, where=~(cz > 0))
    return out


@dataclass(frozen=True)
class PerezState:
    """The Perez sky quantities derived from a weather record (all for reporting).

    epsilon: sky clearness [-]; delta: sky brightness [-]; clearness_bin: 1..8
    coefficients: (a, b, c, d, e) [-]; zenith_deg: solar zenith used [deg] (clipped to 90)
    *_w_m2: irradiances [W/m²]; *_lx: illuminances [lx]
    """

    epsilon: float
    delta: float
    clearness_bin: int
    coefficients: tuple[float, float, float, float, float]
    zenith_deg: float
    diffuse_horizontal_irradiance_w_m2: float
    direct_normal_irradiance_w_m2: float
    diffuse_horizontal_illuminance_lx: float
    direct_normal_illuminance_lx: float


def perez_state(
    position: SunPosition,
    *,
    diffuse_horizontal_irradiance_w_m2: float | None = None,
    direct_normal_irradiance_w_m2: float | None = None,
    diffuse_horizontal_illuminance_lx: float | None = None,
    direct_normal_illuminance_lx: float | None = None,
    day_of_year: int | None = None,
    precipitable_water_cm: float = DEFAULT_PRECIPITABLE_WATER_CM,
    max_iterations: int = 50,
) -> PerezState:
    """Clearness, brightness, coefficients and photometric levels of a Perez sky.

    From irradiance [W/m²]: ε and Δ directly (Perez et al. 1990 eqs 1–2), illuminances by the
    1990 luminous efficacy model. From illuminance [lx] only: the irradiances are found by
    fixed-point iteration D = E_d / K_d(ε, Δ), I = E_n / K_b(ε, Δ) (starting from an efficacy
    of 110 lm/W, at most ``max_iterations`` steps, as gendaylit does for -L input). When both
    are given, irradiance sets ε and Δ and the illuminances given are used as the levels.
    The day of year comes from the sun position when it has one, else ``day_of_year``, else
    the mean Sun–Earth distance is assumed. A zero diffuse value gives a dark sky (bin 1,
    Δ = 0, all levels as given).
    """
    z = float(np.radians(min(max(position.zenith_deg, 0.0), 90.0)))
    doy = position.day_of_year if position.day_of_year is not None else day_of_year
    have_irr = diffuse_horizontal_irradiance_w_m2 is not None and direct_normal_irradiance_w_m2 is not None
    have_ill = diffuse_horizontal_illuminance_lx is not None and direct_normal_illuminance_lx is not None
    if not (have_irr or have_ill):
        raise ValueError("give diffuse horizontal and direct normal as irradiance or illuminance")
    if have_irr:
        dh, dn = float(diffuse_horizontal_irradiance_w_m2), float(direct_normal_irradiance_w_m2)
    else:
        k0 = 110.0
        dh, dn = diffuse_horizontal_illuminance_lx / k0, direct_normal_illuminance_lx / k0
    if dh <= 0.0:
        coeffs = perez_coefficients(1.0, 0.0, z)
        return PerezState(
            1.0,
            0.0,
            1,
            coeffs,
            float(np.degrees(z)),
            0.0,
            dn if have_irr else 0.0,
            0.0,
            float(direct_normal_illuminance_lx or 0.0),
        )
    if have_irr:
        eps, delta = perez_clearness(dh, dn, z), perez_brightness(dh, z, doy)
        k_d, k_b = perez_luminous_efficacy(eps, delta, z, precipitable_water_cm)
        e_dh = diffuse_horizontal_illuminance_lx if have_ill else dh * k_d
        e_dn = direct_normal_illuminance_lx if have_ill else dn * k_b
    else:
        e_dh, e_dn = float(diffuse_horizontal_illuminance_lx), float(direct_normal_illuminance_lx)
        for _ in range(max_iterations):
            eps, delta = perez_clearness(dh, dn, z), perez_brightness(dh, z, doy)
            k_d, k_b = perez_luminous_efficacy(eps, delta, z, precipitable_water_cm)
            dh_new = e_dh / k_d
            dn_new = e_dn / k_b if k_b > 1.0 else dn
            done = abs(dh_new - dh) <= 1e-9 * dh and abs(dn_new - dn) <= 1e-9 * max(dn, 1.0)
            dh, dn = dh_new, dn_new
            if done:
                break
        eps, delta = perez_clearness(dh, dn, z), perez_brightness(dh, z, doy)
    return PerezState(
        epsilon=float(eps),
        delta=float(delta),
        clearness_bin=perez_clearness_bin(eps),
        coefficients=perez_coefficients(eps, delta, z),
        zenith_deg=float(np.degrees(z)),
        diffuse_horizontal_irradiance_w_m2=float(dh),
        direct_normal_irradiance_w_m2=float(dn),
        diffuse_horizontal_illuminance_lx=float(e_dh),
        direct_normal_illuminance_lx=float(e_dn),
    )


def perez_state_for_sky(sky, position: SunPosition | None = None) -> PerezState:
    """PerezState of an engine.scene.PerezSky (its sun position resolved if not given)."""
    if position is None:
        position = sun_position_for_sky(sky)
    return perez_state(
        position,
        diffuse_horizontal_irradiance_w_m2=sky.diffuse_horizontal_irradiance_w_m2,
        direct_normal_irradiance_w_m2=sky.direct_normal_irradiance_w_m2,
        diffuse_horizontal_illuminance_lx=sky.diffuse_horizontal_illuminance_lx,
        direct_normal_illuminance_lx=sky.direct_normal_illuminance_lx,
        day_of_year=sky.day_of_year,
    )


__all__ = [
    "DEFAULT_PRECIPITABLE_WATER_CM",
    "MIN_PEREZ_BRIGHTNESS",
    "PEREZ_CLEARNESS_BIN_EDGES",
    "PEREZ_MIN_COS_ZENITH",
    "SOLAR_CONSTANT_W_M2",
    "PerezState",
    "extraterrestrial_irradiance_w_m2",
    "perez_brightness",
    "perez_clearness",
    "perez_clearness_bin",
    "perez_coefficients",
    "perez_luminous_efficacy",
    "perez_relative_luminance",
    "perez_state",
    "perez_state_for_sky",
    "relative_airmass",
]
