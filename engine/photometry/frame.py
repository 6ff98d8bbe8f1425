"""Placing a C-γ distribution in the world: aim, spin, and intensity towards directions.

The frame follows ``engine.scene.PhotometricLuminaire``: with aim −z and spin 0 the C0
plane points along +x and C90 along +y; γ is measured from the aim (nadir). For another
aim, the aim −z frame is carried by the smallest rotation taking −z onto the aim (a
luminaire tilted towards +x lifts its C0 side); for aim +z, where that rotation is not
unique, a half-turn about +x (C0 stays +x, C90 becomes −y). ``spin_deg`` then turns C0
and C90 about the aim, counter-clockwise seen from behind the luminaire looking along
the aim (with aim −z, spin 90 turns C0 to +y).
"""

from __future__ import annotations

import numpy as np

from engine.errors import PhotometryError
from engine.photometry.distribution import IntensityDistribution


def _rotate(v: np.ndarray, axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rodrigues rotation of v (3,) about the unit axis (3,) by angle [rad], right-handed."""
    return (
        v * np.cos(angle_rad)
        + np.cross(axis, v) * np.sin(angle_rad)
        + axis * np.dot(axis, v) * (1 - np.cos(angle_rad))
    )


def luminaire_frame(aim, spin_deg: float = 0.0) -> np.ndarray:
    """Rows (C0 axis, C90 axis, nadir) of the luminaire frame in world coordinates, (3, 3)."""
    n = np.asarray(aim, dtype=float)
    norm = np.linalg.norm(n)
    if n.shape != (3,) or not np.isfinite(norm) or norm < 1e-12:
        raise PhotometryError(f"aim must be a non-zero 3-vector, got {aim!r}")
    n = n / norm
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(down, n)
    s, c = np.linalg.norm(axis), float(np.dot(down, n))
    x0 = np.array([1.0, 0.0, 0.0])
    if s > 1e-12:
        x0 = _rotate(x0, axis / s, float(np.arctan2(s, c)))
    elif c < 0:  # aim +z: half-turn about +x
        x0 = np.array([1.0, 0.0, 0.0])
    x0 = x0 - n * np.dot(x0, n)
    x0 /= np.linalg.norm(x0)
    c0 = _rotate(x0, -n, np.radians(spin_deg))
    c90 = np.cross(c0, n)
    return np.vstack([c0, c90, n])


def local_angles_deg(directions, aim, spin_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """C and γ angles [deg] of world unit directions (m, 3) leaving the luminaire: (m,), (m,)."""
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    frame = luminaire_frame(aim, spin_deg)
    local = d @ frame.T  # (m, 3): components along C0, C90, nadir
    c = np.degrees(np.arctan2(local[:, 1], local[:, 0])) % 360.0
    g = np.degrees(np.arccos(np.clip(local[:, 2], -1.0, 1.0)))
    return c, g


def intensity_toward_cd(dist: IntensityDistribution, directions, aim, spin_deg: float = 0.0) -> np.ndarray:
    """Intensity [cd] (m,) of a placed luminaire towards world unit directions (m, 3).

    ``directions`` point from the luminaire to the receiver; ``aim`` (3,) is the nadir
    direction; ``spin_deg`` [deg] as in the module docstring.
    """
    c, g = local_angles_deg(directions, aim, spin_deg)
    return dist.intensity_cd(c, g)
