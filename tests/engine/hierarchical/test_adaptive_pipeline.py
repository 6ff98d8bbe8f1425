"""settings.mesh = "adaptive" in the pipeline: the leaf PatchSet, the result document,
sensors against the uniform pipeline, energy, pictures, and the combinations refused."""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import SceneError
from engine.hierarchical import HierarchySettings, hierarchical_radiosity
from engine.hierarchical.method import parameters
from engine.hierarchical.patchset import leaf_patch_set
from engine.pipeline import simulate
from engine.scene import load_scene

from .test_hierarchical import desk_room


def desk_document(**settings):
    """The desk room of test_hierarchical with a floor grid and a workplane grid at 0.8 m
    (5 cm above the desk top)."""
    doc = desk_room().model_dump(mode="json")
    doc["sensors"] = [
        {
            "name": "floor",
            "type": "grid",
            "surface": "floor",
            "spacing_m": 0.25,
            "height_m": 0.0,
            "inset_m": 0.1,
        },
        {
            "name": "workplane",
            "type": "grid",
            "surface": "floor",
            "spacing_m": 0.3,
            "height_m": 0.8,
            "inset_m": 0.3,
        },
    ]
    doc["settings"] = {"patch_size_m": 0.5, "quality": "draft", **settings}
    return doc


@pytest.fixture(scope="module")
def adaptive():
    return simulate(load_scene(desk_document(mesh="adaptive")))


def test_leaf_patch_set_overlays_the_two_sides_of_the_desk():
    # The desk top's two sides are separate quadtrees refined independently (its lit top
    # and dark underside); the leaf PatchSet makes them congruent so that each triangle
    # carries a front and a back patch, as engine.patches' two-sided surfaces do.
    sol = hierarchical_radiosity(
        desk_room(), HierarchySettings(mesh="adaptive", root_size_m=0.5, max_level=3)
    )
    lp = leaf_patch_set(sol.forest, sol.leaves, sol.patches)
    ps = lp.patches
    assert lp.forest.n > sol.forest.n  # the overlay had to subdivide one side
    # every surface side is covered exactly: per element, as much area as the coarse mesh
    coarse = sol.patches
    np.testing.assert_allclose(
        np.bincount(ps.element, ps.area_m2, len(ps.elements)),
        np.bincount(coarse.element, coarse.area_m2, len(coarse.elements)),
        rtol=1e-12,
    )
    # every leaf is drawn, by pieces whose areas add up to its own
    np.testing.assert_allclose(np.bincount(lp.leaf, ps.area_m2, sol.n_elements), sol.leaf_area_m2, rtol=1e-12)
    # triangles wound along their front patch's normal; back patches face the other way
    v = ps.vertices_m[ps.triangles]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    np.testing.assert_allclose(n, ps.normal[ps.triangle_front_patch], atol=1e-12)
    two = ps.triangle_back_patch >= 0
    assert two.sum() > 0
    np.testing.assert_allclose(ps.normal[ps.triangle_back_patch[two]], -n[two], atol=1e-12)
    f, back = ps.triangle_front_patch[two], ps.triangle_back_patch[two]
    np.testing.assert_allclose(ps.centroid_m[back], ps.centroid_m[f], atol=1e-12)
    np.testing.assert_allclose(ps.area_m2[back], ps.area_m2[f], rtol=1e-12)
    # and each piece lies inside the leaf whose values it carries, on its side
    leaf_el = lp.source_element
    st = np.stack(parameters(sol.forest, leaf_el, ps.centroid_m), axis=1)
    assert ((st > 0) & (st < 1)).all()
    np.testing.assert_allclose(sol.forest.normal[leaf_el], ps.normal, atol=1e-12)


def test_adaptive_pipeline_agrees_with_the_uniform_pipeline(adaptive):
    # Two independent methods on the same room: the uniform pipeline at 12.5 cm patches
    # (hemisphere form factors by rays, sensors by gather rays: Monte Carlo) and the
    # adaptive mesh (contour form factors with shadow rays, E0 at the point + gathered
    # indirect). Observed, worst / rms over the mean: floor 1.17 % / 0.31 %, workplane
    # 0.35 % / 0.26 %; the uniform run's own noise (noise_lx) is 0.17 % / 0.09 % rms.
    uniform = simulate(load_scene(desk_document(patch_size_m=0.125, quality="standard", sensor_rays=8192)))
    for a, u in zip(adaptive.sensors, uniform.sensors, strict=True):
        assert a.name == u.name
        np.testing.assert_allclose(a.points_m, u.points_m)
        e = np.abs(a.illuminance_lx - u.illuminance_lx) / u.illuminance_lx.mean()
        assert e.max() < 0.03 and np.sqrt(np.mean(e**2)) < 0.01, a.name
        assert (a.noise_lx == 0).all()
    # the same document, with the mesh section added
    doc, ref = adaptive.document, uniform.document
    assert set(ref) | {"mesh"} == set(doc)
    assert doc["settings"]["mesh"] == "adaptive" and ref["settings"]["mesh"] == "uniform"
    assert [s["name"] for s in doc["surfaces"]] == [s["name"] for s in ref["surfaces"]]
    assert set(doc["sensors"][0]) == set(ref["sensors"][0])
    m = doc["mesh"]
    assert m["leaf_elements"] == doc["counts"]["leaf_elements"] == sum(m["leaves_per_level"])
    assert m["leaves_per_level"][3] > 0  # refined to the deepest level at the shadow edge
    # fewer leaves than the 12.5 cm uniform run has patches (observed 1710 against 3404;
    # the 6.25 cm mesh the penumbra needs has 13 576)
    assert m["leaf_elements"] < uniform.patches.n_patches


def test_adaptive_energy_balance_closes(adaptive):
    # emitted = absorbed + escaped: the panel's 3000 lm, absorbed on the leaves
    # (Σ A (1 − ρ) E) and by black back faces, escaped (none: the room is closed). The
    # escape and back-face fractions come from hemisphere rays on the root patches,
    # independent of the links, so the balance checks the links' transport (observed
    # 0.25 %; the uniform pipeline: 0.06 %).
    e = adaptive.energy
    assert e.emitted_lm == pytest.approx(3000.0)
    assert abs(e.balance_error) < 1e-2
    assert abs(e.direct_on_surfaces_lm / 3000.0 - 1) < 5e-3
    assert e.escaped_lm < 1e-3 * e.emitted_lm
    assert sum(e.absorbed_per_element_lm.values()) == pytest.approx(e.absorbed_lm, rel=1e-9)


def test_adaptive_luminaire_groups_add_up_and_scale(adaptive):
    # Two panels in two groups: each group's part is its own light's (push–pull of that
    # group's E0 on the final links), the parts add up to the total, and doubling one
    # panel's flux doubles its part (linearity) on the same mesh.
    doc = desk_document(mesh="adaptive")
    second = dict(doc["luminaires"][0], name="panel 2", center=[0.6, 0.6, 2.69], flux_lm=1500.0)
    doc["luminaires"].append(second)
    sol = simulate(load_scene(doc))
    floor = sol.sensors[0]
    parts = floor.luminaire_groups_lx
    assert set(parts) == {"panel", "panel 2"}
    np.testing.assert_allclose(parts["panel"] + parts["panel 2"], floor.illuminance_lx, rtol=1e-12)
    assert (parts["panel 2"] > 0).all()
    # group parts against the single-panel run (its own, different mesh): within 2 %
    # (observed 0.12 %)
    alone = adaptive.sensors[0].illuminance_lx
    e = np.abs(parts["panel"] - alone) / alone.mean()
    assert e.max() < 0.02
    assert sol.energy.emitted_lm == pytest.approx(4500.0)
    assert abs(sol.energy.balance_error) < 1e-2


def test_adaptive_pictures_draw_the_leaves(adaptive, tmp_path):
    from PIL import Image

    from engine.render import render_solution

    paths = render_solution(adaptive, tmp_path, size_px=(160, 120))
    names = {p.name for p in paths}
    assert {"room.glb", "room.vtp", "mesh.png", "mesh.vtp"} <= names
    import pyvista as pv

    mesh = pv.read(str(tmp_path / "mesh.vtp"))
    assert mesh.n_cells == adaptive.document["mesh"]["leaf_elements"]
    np.testing.assert_allclose(mesh.compute_cell_sizes()["Area"].sum(), adaptive.mesh.leaf_area_m2.sum())
    room = pv.read(str(tmp_path / "room.vtp"))
    assert len(np.unique(room.cell_data["patch"])) == adaptive.patches.n_patches
    img = np.asarray(Image.open(tmp_path / "mesh.png").convert("RGB"), dtype=float)
    assert img.shape[0] >= 120 and img.std() > 10  # something drawn, not a blank frame


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"materials": {"tint": {"reflectance": 0.1, "transmittance_rgb": [0.6, 0.5, 0.3]}}}, "tinted"),
        ({"settings": {"mesh": "adaptive", "form_factors": "exact"}}, "form_factors"),
        ({"observers": [{"name": "eye", "position": [1, 1, 1.2], "direction": [1, 0, 0]}]}, "observers"),
    ],
    ids=["tinted glazing", "form_factors", "observers"],
)
def test_adaptive_refuses_what_it_does_not_model(change, words):
    doc = desk_document(mesh="adaptive")
    for key, value in change.items():
        doc[key] = {**doc[key], **value} if isinstance(doc.get(key), dict) and key != "sky" else value
    with pytest.raises(SceneError, match=words) as err:
        simulate(load_scene(doc))
    assert err.value.path == ("settings", "mesh")


def test_adaptive_refuses_glazing_in_a_two_sided_surface():
    # links stop at glazing: a pane lit from both sides (a partition) is refused
    # (daylight and one-sided windows: test_adaptive_daylight.py)
    doc = desk_document(mesh="adaptive")
    doc["materials"]["glass"] = {"reflectance": 0.08, "transmittance": 0.7}
    south = next(s for s in doc["surfaces"] if s["name"] == "south wall")
    south["two_sided"] = True
    south["apertures"] = [
        {"name": "window", "material": "glass", "vertices": [[1, 0, 1], [2, 0, 1], [2, 0, 2], [1, 0, 2]]}
    ]
    with pytest.raises(SceneError, match="glazing") as err:
        simulate(load_scene(doc))
    assert err.value.path == ("settings", "mesh")


def test_mesh_settings_are_checked():
    with pytest.raises(SceneError) as err:
        load_scene(desk_document(mesh="fine"))
    assert err.value.path == ("settings", "mesh")
    with pytest.raises(SceneError) as err:
        load_scene(desk_document(mesh="adaptive", mesh_tolerance=0))
    assert err.value.path == ("settings", "mesh_tolerance")


def test_adaptive_mesh_growth_is_bounded_by_the_patch_limit():
    # the service's patch limit bounds the forest too: a mesh that would grow beyond it
    # is refused naming the setting that drives it, not built
    from engine.errors import ResourceLimitError
    from engine.pipeline import ResourceLimits

    scene = load_scene(desk_document(mesh="adaptive", mesh_tolerance=0.05))
    with pytest.raises(ResourceLimitError) as err:
        simulate(scene, limits=ResourceLimits(max_patches=1000))
    assert err.value.field == "settings.mesh_tolerance" and err.value.allowed == 1000


def test_adaptive_scene_without_luminaires_is_dark():
    # no source: no light anywhere, no refinement below the roots, and no error
    doc = desk_document(mesh="adaptive")
    doc["luminaires"] = []
    sol = simulate(load_scene(doc))
    assert all((s.illuminance_lx == 0).all() for s in sol.sensors)
    assert (sol.irradiance_lx == 0).all() and sol.energy.emitted_lm == 0
    assert sol.document["mesh"]["leaves_per_level"] == [sol.document["mesh"]["root_elements"]]
