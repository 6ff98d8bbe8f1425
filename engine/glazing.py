"""Glazing transmittance versus angle of incidence.

Two models, named as the scene's ``Material.transmission_model``:

``constant``
    τ(θ) = τ_n at every angle of incidence (Radiance's ``trans``-like constant
    transmission). This is the default.

``fresnel_glass``
    Clear single glazing as Radiance's ``glass`` material models it: refractive index
    n = 1.52, a Fresnel reflection r(θ) at each of the two faces for the s and p
    polarisations separately, absorption inside the pane by the internal transmissivity
    t_n raised to the path length 1/cos θ_t (θ_t the refracted angle), and all the
    interreflections between the two faces summed:

        T_pol(θ) = (1 − r_pol)² · t / (1 − r_pol² · t²),   t = t_n^(1 / cos θ_t)
        τ(θ) = (T_s + T_p) / 2

    How τ_n is interpreted: the material's ``transmittance`` is the *total* transmittance
    at normal incidence, τ_n = τ(0) (what glazing data sheets give). The internal
    transmissivity t_n is the root of  τ_n = (1 − R₀)² t_n / (1 − R₀² t_n²)  with
    R₀ = ((n − 1)/(n + 1))², i.e.

        t_n = (√((1 − R₀)⁴ + 4 R₀² τ_n²) − (1 − R₀)²) / (2 R₀² τ_n),

    the same conversion Radiance's manual gives for ``glass`` (its constants 0.8402528435,
    0.0072522239, 0.9166530661 and 0.0036261119 are (1 − R₀)⁴, 4R₀², (1 − R₀)² and 2R₀² for
    n = 1.52). The largest reachable τ_n is that of a non-absorbing pane (t_n = 1):
    2n/(n² + 1) ≈ 0.9183; larger values are clipped to t_n = 1.

Reflection from the glazing is not modelled here (the scene's ``reflectance`` of the material
is the diffuse part); this module gives only the specular transmittance along a ray.
"""

from __future__ import annotations

import numpy as np

GLASS_REFRACTIVE_INDEX = 1.52
"""Refractive index of Radiance's ``glass`` [-]."""

TRANSMISSION_MODELS = ("constant", "fresnel_glass")


def normal_reflectance(n: float = GLASS_REFRACTIVE_INDEX) -> float:
    """Fresnel reflectance of one air–glass face at normal incidence, ((n−1)/(n+1))² [-]."""
    return ((n - 1.0) / (n + 1.0)) ** 2


def internal_transmissivity(tau_normal, n: float = GLASS_REFRACTIVE_INDEX) -> np.ndarray:
    """Internal (single pass) transmissivity t_n [-] giving total normal transmittance
    ``tau_normal`` [-] with interreflections between the two faces; 0 for τ_n = 0, clipped
    to 1 (a clear pane) when τ_n exceeds a lossless pane's 2n/(n² + 1)."""
    tau = np.asarray(tau_normal, dtype=float)
    r0 = normal_reflectance(n)
    a = (1.0 - r0) ** 2
    # The root above, multiplied through by its conjugate: no cancellation for small τ_n.
    t = 2.0 * tau / (a + np.sqrt(a * a + 4.0 * r0 * r0 * tau * tau))
    return np.clip(t, 0.0, 1.0)


def _fresnel_rs_rp(cos_i: np.ndarray, n: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s and p reflectances of an air→glass face and cos of the refracted angle."""
    sin2_t = (1.0 - cos_i * cos_i) / (n * n)
    cos_t = np.sqrt(np.clip(1.0 - sin2_t, 0.0, 1.0))
    rs = ((cos_i - n * cos_t) / (cos_i + n * cos_t)) ** 2
    rp = ((cos_t - n * cos_i) / (cos_t + n * cos_i)) ** 2
    return rs, rp, cos_t


def fresnel_glass_transmittance(tau_normal, cos_incidence, n: float = GLASS_REFRACTIVE_INDEX) -> np.ndarray:
    """Total transmittance [-] of clear single glass (Radiance ``glass`` model).

    tau_normal: total transmittance at normal incidence [-], scalar or broadcastable
    cos_incidence: cosine of the angle of incidence, (m,); the sign is ignored (both
        sides of a pane transmit alike)
    Returns (m,) in [0, τ_n]; τ(0°) = τ_n, τ(90°) = 0.
    """
    c = np.clip(np.abs(np.asarray(cos_incidence, dtype=float)), 0.0, 1.0)
    t_n = internal_transmissivity(tau_normal, n)
    rs, rp, cos_t = _fresnel_rs_rp(c, n)
    path_t = np.power(t_n, 1.0 / np.maximum(cos_t, 1e-12))
    total = np.zeros(np.broadcast(c, t_n).shape)
    for r in (rs, rp):
        total = total + 0.5 * (1.0 - r) ** 2 * path_t / (1.0 - r * r * path_t * path_t)
    return np.where(c > 0.0, total, 0.0)


def transmittance(tau_normal, cos_incidence, model: str = "constant") -> np.ndarray:
    """Transmittance [-] along rays crossing a glazing at the given incidence.

    tau_normal: the material's ``transmittance`` (total, at normal incidence) [-]
    cos_incidence: (m,) cosine of the angle between the ray and the pane's normal (either
        side)
    model: 'constant' or 'fresnel_glass' (see the module docstring)
    Returns (m,).
    """
    c = np.asarray(cos_incidence, dtype=float)
    if model == "constant":
        return np.broadcast_to(np.asarray(tau_normal, dtype=float), c.shape).astype(float)
    if model == "fresnel_glass":
        return fresnel_glass_transmittance(tau_normal, c)
    raise ValueError(f"unknown transmission model {model!r}; expected one of {TRANSMISSION_MODELS}")


def material_transmittance(material, cos_incidence) -> np.ndarray:
    """Transmittance (m,) [-] of an engine.scene.Material at the given incidence cosines."""
    return transmittance(material.transmittance, cos_incidence, material.transmission_model)
