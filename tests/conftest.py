"""Shared fixtures: small scenes built from engine.rooms."""

from __future__ import annotations

import numpy as np
import pytest

from engine.rooms import box_surfaces


def scene_dict(surfaces, materials=None, **extra) -> dict:
    return {"materials": materials or {"wall": {"reflectance": 0.5}}, "surfaces": surfaces, **extra}


@pytest.fixture
def box_dict():
    """A closed 4 × 5 × 3 m box, reflectance 0.5, no lights."""
    return scene_dict(box_surfaces(4.0, 5.0, 3.0))


def surface_form_factor(patches, f, a: str, b: str) -> float:
    """Area-weighted surface-to-surface form factor F_ab from a patch matrix."""
    ia = patches.element == patches.element_index(a)
    ib = patches.element == patches.element_index(b)
    per_patch = np.asarray(f[ia][:, ib].sum(axis=1)).ravel()
    return float(patches.area_m2[ia] @ per_patch / patches.area_m2[ia].sum())
