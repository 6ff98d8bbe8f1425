"""Coarse-to-fine form factors: hierarchical radiosity (Hanrahan, Salzman & Aupperle 1991)
with BF link refinement, coplanar root clusters for the first links (Smits, Arvo &
Greenberg 1994), a direct-light mesh oracle, shadow-ray visibility on the project's
RayTracer and a gather / push–pull solve; results on the leaf elements.

``settings.mesh = "adaptive"`` runs it in the pipeline (``simulate``); docs/methods.md
describes the method as built.
"""

from .direct import direct_at_points_lx, scene_sources
from .elements import Forest, forest_from_patches
from .export import leaf_polydata
from .method import (
    HierarchicalSolution,
    HierarchySettings,
    hierarchical_radiosity,
    leaf_irradiance_at_lx,
)
from .sensors import sensor_illuminance_lx

__all__ = [
    "Forest",
    "HierarchicalSolution",
    "HierarchySettings",
    "direct_at_points_lx",
    "forest_from_patches",
    "hierarchical_radiosity",
    "leaf_irradiance_at_lx",
    "leaf_polydata",
    "scene_sources",
    "sensor_illuminance_lx",
]
