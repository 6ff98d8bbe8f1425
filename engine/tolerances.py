"""All geometric tolerances in one place (as trimesh does), not literals in functions."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Geometric tolerances [m] unless stated."""

    planarity_m: float = 1e-3
    """Largest distance of a vertex from its polygon's best-fit plane."""
    min_area_m2: float = 1e-8
    """Smaller polygons are degenerate."""
    in_plane_m: float = 1e-3
    """An aperture's vertices must lie this close to the parent's plane."""
    boundary_m: float = 1e-6
    """Slack when checking that a cut-out lies inside its parent."""
    ray_offset_rel: float = 1e-6
    """Ray origin offset as a fraction of the scene's bounding-box diagonal."""
    ray_offset_min_m: float = 1e-6
    """Smallest ray origin offset."""
    min_patch_area_rel: float = 1e-6
    """Cut pieces smaller than this fraction of a grid cell are dropped as slivers."""


TOL = Tolerances()
