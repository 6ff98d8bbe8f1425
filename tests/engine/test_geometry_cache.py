"""Geometry-only work is reused when only materials or lights change."""

from __future__ import annotations

import numpy as np

from engine.cache import GeometryCache, geometry_key, load_artefact, save_artefact
from engine.pipeline import build_geometry, simulate
from engine.rooms import office
from engine.scene import load_scene


def draft_office(**changes):
    doc = office(quality="draft")
    doc["materials"]["wall"]["reflectance"] = changes.get("wall", 0.5)
    if "flux" in changes:
        for lum in doc["luminaires"]:
            lum["flux_lm"] = changes["flux"]
    if "patch" in changes:
        doc["settings"]["patch_size_m"] = changes["patch"]
    return load_scene(doc)


def test_key_ignores_materials_and_lights_but_not_geometry():
    base = draft_office()
    s = base.settings.resolved()
    assert geometry_key(base, s) == geometry_key(draft_office(wall=0.7, flux=100), s)
    other = draft_office(patch=0.3)
    assert geometry_key(base, s) != geometry_key(other, other.settings.resolved())


def test_cached_run_equals_fresh_run(tmp_path):
    cache = GeometryCache(tmp_path)
    simulate(draft_office(), cache=cache)
    changed = draft_office(wall=0.7, flux=2000)
    reused = simulate(changed, cache=cache)
    assert reused.document["counts"]["geometry_reused"]
    fresh = simulate(changed)
    np.testing.assert_array_equal(reused.exitance_lm_m2, fresh.exitance_lm_m2)
    np.testing.assert_array_equal(reused.sensors[0].illuminance_lx, fresh.sensors[0].illuminance_lx)
    # a new process would find it on disk
    disk = GeometryCache(tmp_path)
    again = simulate(changed, cache=disk)
    assert again.document["counts"]["geometry_reused"]
    np.testing.assert_array_equal(again.exitance_lm_m2, fresh.exitance_lm_m2)


def test_artefact_round_trips_through_npz(tmp_path):
    scene = draft_office()
    art = build_geometry(scene, scene.settings.resolved())
    save_artefact(art, tmp_path / "a.npz")
    back = load_artefact(tmp_path / "a.npz")
    assert back.key == art.key
    assert (back.form_factors.matrix != art.form_factors.matrix).nnz == 0
    np.testing.assert_array_equal(back.patches.centroid_m, art.patches.centroid_m)
    assert [(e.name, e.material, e.area_m2) for e in back.patches.elements] == [
        (e.name, e.material, e.area_m2) for e in art.patches.elements
    ]
    np.testing.assert_array_equal(back.patches.elements[0].frame.normal, art.patches.elements[0].frame.normal)
    assert [lay.name for lay in back.layouts] == [lay.name for lay in art.layouts]
    np.testing.assert_array_equal(back.layouts[0].grid.ij, art.layouts[0].grid.ij)


def test_damaged_cache_entry_is_rebuilt(tmp_path):
    scene = draft_office()
    cache = GeometryCache(tmp_path)
    simulate(scene, cache=cache)
    (entry,) = tmp_path.glob("*.npz")
    entry.write_bytes(b"not an npz")
    sol = simulate(scene, cache=GeometryCache(tmp_path))
    assert not sol.document["counts"]["geometry_reused"]
