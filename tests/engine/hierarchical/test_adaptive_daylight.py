"""settings.mesh = "adaptive" in daylight (docs/methods.md, "The adaptive mesh in
daylight"): E₀ from the sky and the sun through openings without noise, the sidelit office
against a converged uniform run under an overcast and a clear sky with sun, the mesh along
the sun patch's edge and the window, the energy balance, what is still refused, the
CLI's files, and colour solved per band on the same links."""

from __future__ import annotations

import json

import numpy as np
import pytest

from engine.daylight import daylight_scene, through_openings_lx
from engine.errors import SceneError
from engine.hierarchical.daylight import daylight_at_points
from engine.patches import build_patches
from engine.pipeline import material_arrays, simulate
from engine.rays import RayTracer
from engine.rooms import box_surfaces, sidelit_office, site_office
from engine.scene import load_scene
from engine.sensors import sensor_layouts, stacked_sensors
from engine.sky import prepare_sky

CLEAR = {
    "type": "cie_general",
    "sky_type": 12,
    "horizontal_illuminance_lx": 15000.0,
    "ground_reflectance": 0.2,
    "sun_altitude_deg": 35.0,
    "sun_azimuth_deg": 200.0,
    "direct_normal_illuminance_lx": 60000.0,
}
"""CIE standard clear sky (type 12) with the sun south-south-west at 35°: the sun patch on
the floor is a parallelogram whose long edges cross the patch grid at a slant."""
ROOT_M = 1.0  # adaptive roots [m], leaves down to 1/8 of it (mesh_levels 3)


def adaptive_office(sky=None):
    doc = sidelit_office(patch_size_m=ROOT_M, sky=sky)
    doc["settings"].update(mesh="adaptive")
    return simulate(load_scene(doc))


def reference_office(sky=None):
    """The converged uniform run: 12.5 cm patches, 'high' rays (4096 per patch, 8192 per
    sensor): its own sensor noise is 0.17 % rms of the mean (overcast), 0.08 % (clear)."""
    return simulate(load_scene(sidelit_office(quality="high", patch_size_m=0.125, sky=sky)))


@pytest.fixture(scope="module")
def overcast():
    return adaptive_office(), reference_office()


@pytest.fixture(scope="module")
def clear():
    return adaptive_office(CLEAR), reference_office(CLEAR)


def relative_errors(a, b):
    """|a − b| over b's mean, per point."""
    return np.abs(a - b) / b.mean()


def office_receivers(sky, cell_m):
    """The sidelit office's glazing-aware tracer with opening cells of ``cell_m``, its
    prepared sky and its sensor points (df grid then desk centres)."""
    scene = load_scene(sidelit_office(patch_size_m=ROOT_M, sky=sky))
    patches = build_patches(scene, cell_m)
    _, tau = material_arrays(scene, patches)
    ds = daylight_scene(scene, patches, tau, cell_m, RayTracer(patches.vertices_m, patches.triangles))
    pts, nrm, _ = stacked_sensors(sensor_layouts(scene))
    return ds, prepare_sky(scene.sky, scene.north_deg), pts, nrm


def test_e0_through_a_roof_light_is_the_analytic_value_without_noise():
    # A uniform sky of luminance L = E_h / π seen through a clear a × b hole at height c
    # gives, at a floor point below one corner, E = π L F = E_h F with the point-to-
    # parallel-rectangle form factor (Howell's catalogue, B-3):
    # F = 1/(2π) [A/√(1+A²) atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))], A = a/c, B = b/c.
    a, b, c, e_h = 1.2, 0.8, 3.0, 10000.0
    surfaces = box_surfaces(4.0, 4.0, c)
    ceiling = next(s for s in surfaces if s["name"] == "ceiling")
    x0, y0 = 1.0, 1.5
    ceiling["holes"] = [{"vertices": [[x0, y0, c], [x0, y0 + b, c], [x0 + a, y0 + b, c], [x0 + a, y0, c]]}]
    doc = {
        "name": "roof light",
        "materials": {"wall": {"reflectance": 0.5}},
        "surfaces": surfaces,
        "sky": {"type": "uniform", "horizontal_illuminance_lx": e_h},
        "settings": {"patch_size_m": 0.5},
    }
    scene = load_scene(doc)
    patches = build_patches(scene, 0.5)
    _, tau = material_arrays(scene, patches)
    ds = daylight_scene(scene, patches, tau, 0.5, RayTracer(patches.vertices_m, patches.triangles))
    sky = prepare_sky(scene.sky, scene.north_deg)
    A, B = a / c, b / c
    sa, sb = np.sqrt(1 + A * A), np.sqrt(1 + B * B)
    f = (A / sa * np.arctan(B / sa) + B / sb * np.arctan(A / sb)) / (2 * np.pi)
    pts = np.array([[x0, y0, 0.0], [2.0, 2.0, 0.0], [3.5, 0.5, 0.0], [x0, y0, 0.0]])
    nrm = np.tile([0.0, 0.0, 1.0], (4, 1))
    day = daylight_at_points(ds, sky, pts, nrm, seed=0)
    assert day.sky_lx[0] == pytest.approx(e_h * f, rel=1e-4)
    assert (day.sun_lx == 0).all() and (day.sky_open_lx == 0).all()  # a closed room, no sun
    # deterministic: the same value for a point whatever the seed and whatever else is asked
    alone = daylight_at_points(ds, sky, pts[:1], nrm[:1], seed=7)
    assert alone.sky_lx[0] == day.sky_lx[0] == day.sky_lx[3]


@pytest.mark.parametrize(("sky", "elements_rms", "sensors_rms"), [(None, 0.01, 0.003), (CLEAR, 0.04, 0.004)])
def test_deterministic_e0_against_the_uniform_pipelines_estimator(sky, elements_rms, sensors_rms):
    # The sky through the window at the office's sensor points: the adaptive mesh's
    # midpoint rule (elements: 1 m cells, 3 × 3 points per cell; sensors: 0.25 m cells,
    # 3 × 3) against the uniform pipeline's jittered estimator converged (0.25 m cells,
    # 8 × 8 random points per cell). Observed rms over the mean: elements 0.31 % overcast,
    # 2.6 % clear (the circumsolar sky across a 1 m cell); sensors 0.04 % / 0.10 %; the
    # uniform standard run's own jittered 3 × 3 on 0.25 m cells: 0.19 % / 0.70 %.
    ds_fine, sky_d, pts, nrm = office_receivers(sky, 0.25)
    ref = through_openings_lx(ds_fine, sky_d, pts, nrm, seed=11, per_side=8)[0]
    ds_root = office_receivers(sky, ROOT_M)[0]
    elements = daylight_at_points(ds_root, sky_d, pts, nrm, seed=0).sky_via_lx
    sensors = daylight_at_points(ds_fine, sky_d, pts, nrm, seed=0).sky_via_lx
    assert np.sqrt(np.mean(relative_errors(elements, ref) ** 2)) < elements_rms
    assert np.sqrt(np.mean(relative_errors(sensors, ref) ** 2)) < sensors_rms


def test_overcast_sensors_and_daylight_factors_agree_with_the_converged_uniform_run(overcast):
    # Observed (worst / rms over the mean): df grid 1.8 % / 0.43 %, desk centres 0.8 %
    # (their indirect part is 1.9 % low: the links' transport, see the energy balance).
    # Tolerance 5 % / 1.5 %: a few times the observed, below what the unrefined 1 m roots
    # give on the uniform mesh (13.7 % / 1.9 %, benchmarks/results/adaptive_daylight.md).
    a, ref = overcast
    for s, r, worst in zip(a.sensors, ref.sensors, (0.05, 0.02), strict=True):
        np.testing.assert_allclose(s.points_m, r.points_m)
        e = relative_errors(s.illuminance_lx, r.illuminance_lx)
        assert e.max() < worst and np.sqrt(np.mean(e**2)) < 0.015, s.name
        # the daylight factor and its split (observed worst 1.8 % and 1.7 %): the sky
        # component is direct light, the internally reflected one the leaves' light
        for key, tol in (("daylight_factor_pct", 0.05), ("sky_component_pct", 0.03)):
            e = relative_errors(getattr(s, key), getattr(r, key))
            assert e.max() < tol, (s.name, key)
        irc, irc_ref = s.internally_reflected_component_pct, r.internally_reflected_component_pct
        assert abs(irc.mean() / irc_ref.mean() - 1) < 0.03, s.name  # observed 1.0 % / 1.6 % low
        np.testing.assert_allclose(
            s.sky_component_pct + s.externally_reflected_component_pct + irc,
            s.daylight_factor_pct,
            rtol=1e-9,
        )
    m = a.document["mesh"]
    # far fewer elements than the reference's 12 244 patches (observed 2840 leaves)
    assert m["leaf_elements"] < ref.patches.n_patches / 3


def test_overcast_mesh_is_finer_near_the_window(overcast):
    # the window's light falls off with distance: floor leaves within 1 m of the window
    # wall are smaller than those in the back half of the room (observed 0.017 m² on
    # average, 354 leaves, against 0.148 m², 162 leaves: 8.7 ×)
    a, _ = overcast
    f = a.mesh.forest
    leaves = a.mesh.leaves
    floor = leaves[np.isclose(f.normal[leaves, 2], 1.0) & np.isclose(f.centre_m(leaves)[:, 2], 0.0)]
    y = f.centre_m(floor)[:, 1]
    near, far = f.area_m2[floor[y < 1.0]], f.area_m2[floor[y > 4.0]]
    assert near.mean() < far.mean() / 4


def test_clear_sky_sensors_agree_with_the_converged_uniform_run(clear):
    # Observed (worst / rms over the mean): df grid 1.4 % / 0.28 %, desk centres 1.2 %
    # (indirect low, as under the overcast sky); tolerances as there.
    a, ref = clear
    for s, r, worst in zip(a.sensors, ref.sensors, (0.05, 0.02), strict=True):
        e = relative_errors(s.illuminance_lx, r.illuminance_lx)
        assert e.max() < worst and np.sqrt(np.mean(e**2)) < 0.015, s.name
        assert s.daylight_factor_pct is None  # not defined under a sky with sun
        np.testing.assert_allclose(s.daylight_lx, s.illuminance_lx)  # daylight only


def sun_patch_lit(points_m, sun, window):
    """Whether floor points (m, 3) see the sun through the window (x0, z0, x1, z1) in the
    plane y = 0: the ray towards the sun crosses y = 0 inside it (the desks' shade left
    out: the sun patch lies in front of them)."""
    x0, z0, x1, z1 = window
    t = -points_m[:, 1] / sun[1]
    x = points_m[:, 0] + t * sun[0]
    z = points_m[:, 2] + t * sun[2]
    return (x > x0) & (x < x1) & (z > z0) & (z < z1)


def test_clear_sky_mesh_follows_the_sun_patch_edge(clear):
    # Floor leaves cut by the sun patch's edge (its corners lit and unlit, by geometry:
    # the window projected along the sun) against leaves well inside the patch and well
    # away from it, in the back of the room (nearer the window the sky's own gradient
    # refines the floor, and at the desks their shade: other edges the mesh follows): the
    # sun patch's edge is meshed at the deepest level, the rest stays coarse.
    a, _ = clear
    alt, az = np.radians(CLEAR["sun_altitude_deg"]), np.radians(CLEAR["sun_azimuth_deg"])
    sun = np.array([np.cos(alt) * np.sin(az), np.cos(alt) * np.cos(az), np.sin(alt)])
    window = (0.5, 0.9, 5.5, 2.4)
    f, leaves = a.mesh.forest, a.mesh.leaves
    floor = leaves[np.isclose(f.normal[leaves, 2], 1.0) & np.isclose(f.centre_m(leaves)[:, 2], 0.0)]
    corners = f.polygons_m(floor)  # (m, 4, 3)
    lit = sun_patch_lit(corners.reshape(-1, 3), sun, window).reshape(-1, 4)
    edge = lit.any(axis=1) & ~lit.all(axis=1)
    # "well inside" / "well away": a 0.5 m margin around the leaf is lit / unlit throughout
    c = f.centre_m(floor)
    ring = np.array([[dx, dy, 0.0] for dx in (-0.5, 0, 0.5) for dy in (-0.5, 0, 0.5)])
    around = sun_patch_lit((c[:, None, :] + ring[None]).reshape(-1, 3), sun, window).reshape(len(c), -1)
    inside = lit.all(axis=1) & around.all(axis=1)
    away = ~lit.any(axis=1) & ~around.any(axis=1) & (c[:, 1] > 4.5)
    assert edge.sum() > 20 and inside.sum() > 0 and away.sum() > 0
    level = f.level[floor]
    deepest = a.settings.mesh_levels
    # observed: all 96 edge leaves at level 3 (0.016 m²); inside the patch (14 leaves)
    # level 1 (0.25 m²); away (26) mean level 0.3 (0.77 m²)
    assert (level[edge] == deepest).mean() > 0.9
    assert level[inside].mean() < deepest - 1.5
    assert level[away].mean() < deepest - 1.5
    # and the leaves along the edge are far smaller than those inside or away from it
    assert f.area_m2[floor[edge]].mean() < f.area_m2[floor[inside]].mean() / 8


@pytest.mark.parametrize("which", ["overcast", "clear"])
def test_daylight_energy_balance_closes(which, request):
    # Light in: the flux entering through the window, measured at the window (the
    # uniform run's independent ray estimate, engine.daylight.opening_inflow_lm); out:
    # absorbed on the leaves, and escaped (reflected light the glazing transmits, τ_n of
    # what reaches it). Observed 0.57 % (overcast; the links lose 0.5 % of the light) and
    # 0.21 % (clear with sun: the leaves' sun integrated over each leaf; read at their
    # four midpoints instead it was −1.2 %); the uniform 'standard' run: −0.20 % / −0.74 %.
    a, ref = request.getfixturevalue(which)
    e, er = a.energy, ref.energy
    assert e.emitted_lm == pytest.approx(er.emitted_lm, rel=5e-3)  # the same light enters (0.01 %)
    assert abs(e.balance_error) < 1e-2
    assert e.escaped_lm == pytest.approx(er.escaped_lm, rel=0.15)  # observed −5.9 % / −2.4 %
    assert sum(e.absorbed_per_element_lm.values()) == pytest.approx(e.absorbed_lm, rel=1e-9)
    # the glazing absorbs only 1 − ρ − τ of what falls on it
    assert 0 < e.absorbed_per_element_lm["window"] < 0.05 * e.absorbed_lm


def test_adaptive_daylight_still_refuses_what_it_does_not_model():
    # a window in a two-sided wall with an overhang and an opposite building: reflected
    # light would cross the glazing, which the links do not do
    with pytest.raises(SceneError, match="glazing") as err:
        load_scene({**site_office(), "settings": {"mesh": "adaptive"}})
    assert err.value.path == ("settings", "mesh")
    # an opaque shade outside a one-sided window
    doc = sidelit_office(patch_size_m=ROOT_M)
    doc["settings"]["mesh"] = "adaptive"
    doc["surfaces"].append(
        {
            "name": "fin",
            "material": "wall",
            "two_sided": True,
            "vertices": [[0.3, -1.0, 0.9], [0.3, 0.0, 0.9], [0.3, 0.0, 2.4], [0.3, -1.0, 2.4]],
        }
    )
    with pytest.raises(SceneError, match="outside glazing") as err:
        load_scene(doc)
    assert err.value.path == ("settings", "mesh")
    doc = sidelit_office(patch_size_m=ROOT_M)
    doc["settings"]["mesh"] = "adaptive"
    doc["observers"] = [{"name": "eye", "position": [3, 4, 1.2], "direction": [0, -1, 0]}]
    with pytest.raises(SceneError, match="observers") as err:
        load_scene(doc)
    assert err.value.path == ("settings", "mesh")


def test_cli_runs_an_adaptive_daylight_scene(tmp_path):
    from service.cli import main

    doc = sidelit_office(patch_size_m=ROOT_M, sky=CLEAR, desks=1)
    doc["settings"].update(mesh="adaptive", mesh_levels=2)
    doc["materials"]["floor"] = {"reflectance_rgb": [0.35, 0.2, 0.1]}  # a warm floor: RGB pictures
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(doc))
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "--out", str(out), "-q"]) == 0
    res = json.loads((out / "result.json").read_text())
    assert res["settings"]["mesh"] == "adaptive" and res["mesh"]["leaves_per_level"][2] > 0
    assert abs(res["energy"]["balance_error"]) < 0.02
    assert res["colour"]["bands"] == ["r", "g", "b"]
    grid = res["sensors"][0]
    assert min(grid["daylight_illuminance_lx"]) > 0 and max(grid["illuminance_lx"]) > 10000  # the sun
    # the daylight section: the sky and the flux entering through the window
    assert res["daylight"]["entering_lm"]["window"] == pytest.approx(res["energy"]["emitted_lm"], rel=1e-9)
    for name in ("mesh.png", "mesh.vtp", "room.vtp", "room.glb"):
        assert (out / name).exists(), name
    assert any(p.name.startswith("view-") for p in out.iterdir())


def test_luminaires_with_a_window_close_the_balance():
    # No sky: the desk room's panel with a one-sided window. The window reflects ρ and
    # passes τ_n of the light on it out of the room: direct (the panel's light on the
    # pane) and reflected, both counted as escaping; the balance closes as without it
    # (observed 0.25 %; 118 lm escape, 82 lm of it the panel's direct light).
    from .test_adaptive_pipeline import desk_document

    doc = desk_document(mesh="adaptive")
    doc["materials"]["glass"] = {"reflectance": 0.08, "transmittance": 0.7}
    south = next(s for s in doc["surfaces"] if s["name"] == "south wall")
    south["apertures"] = [
        {"name": "window", "material": "glass", "vertices": [[1, 0, 1], [1, 0, 2], [2, 0, 2], [2, 0, 1]]}
    ]  # wound as the wall, facing into the room
    sol = simulate(load_scene(doc))
    e = sol.energy
    assert e.emitted_lm == pytest.approx(3000.0)
    assert abs(e.balance_error) < 1e-2
    lum = sol.direct.components[0]
    window = np.array([el.name == "window" for el in sol.patches.elements])[sol.patches.element]
    # what the pane passes of the panel's direct light: τ_n A E₀ on its patches
    np.testing.assert_allclose(
        lum.through_glazing_lm[window], 0.7 * (sol.patches.area_m2 * lum.patches_lx)[window]
    )
    assert e.escaped_lm > lum.through_glazing_lm.sum() > 0


def closed_box(reflectance_rgb, mesh="adaptive"):
    """A closed 4 × 3 × 2.5 m box, every surface of one material, lit by a 1000 lm point
    source of colour (1.0, 0.8, 0.5) off its centre, on the adaptive mesh."""
    return {
        "name": "closed box",
        "materials": {"wall": {"reflectance_rgb": reflectance_rgb}},
        "surfaces": box_surfaces(4.0, 3.0, 2.5),
        "luminaires": [
            {
                "type": "point",
                "name": "lamp",
                "position": [1.3, 1.1, 1.8],
                "flux_lm": 1000.0,
                "colour": [1.0, 0.8, 0.5],
            }
        ],
        "settings": {"patch_size_m": 0.5, "mesh": mesh, "quality": "draft"},
    }


def test_adaptive_scene_without_sensors_runs():
    # no sensor set: an answer on the leaves, no sensor results (and no error)
    sol = simulate(load_scene(closed_box([0.5, 0.5, 0.5])))
    assert sol.sensors == () and sol.energy.emitted_lm == pytest.approx(1000.0)


def test_colour_closed_box_per_band_on_the_same_links():
    # Closed box, uniform ρ_c (issue 13, item 5; energy conservation): the area-mean
    # illuminance of band c is E_c = Φ k_c / (A (1 − ρ_c)), with k_c the source's band
    # factor (colour_c / Y(colour), engine/colour.py), solved once per band on the same
    # links. Observed +0.84 % (r, ρ 0.7: the links' form-factor error, amplified by
    # 1 / (1 − ρ)), +0.03 % (g), −0.05 % (b); the grey box (ρ = Y(ρ_c)) +0.07 %. The red
    # room under this warm light has 12.8 % more photometric light than its grey
    # equivalent (multi-bounce colour), far beyond the tolerance.
    from engine.colour import BANDS, Y_WEIGHTS, luminance_y, source_factors

    rho = np.array([0.7, 0.45, 0.2])
    sol = simulate(load_scene(closed_box(rho.tolist())))
    p = sol.patches
    area = {
        e.name: a for e, a in zip(p.elements, np.bincount(p.element, p.area_m2, len(p.elements)), strict=True)
    }
    total = sum(area.values())
    k = source_factors([1.0, 0.8, 0.5])
    surfaces = sol.document["colour"]["surfaces"]
    band_mean = np.array(
        [sum(area[s["name"]] * s["mean_illuminance_lx"][c] for s in surfaces) / total for c in BANDS]
    )
    expected = 1000.0 * k / (total * (1 - rho))
    np.testing.assert_allclose(band_mean, expected, rtol=0.02)
    # the photometric answer is the bands' Y combination, and differs from the grey room's
    y = float(Y_WEIGHTS @ band_mean)
    assert (p.area_m2 @ sol.irradiance_lx) / total == pytest.approx(y, rel=1e-9)
    grey = simulate(load_scene(closed_box([luminance_y(rho)] * 3)))
    grey_mean = (grey.patches.area_m2 @ grey.irradiance_lx) / total
    assert grey_mean == pytest.approx(1000.0 / (total * (1 - luminance_y(rho))), rel=0.01)
    assert y / grey_mean - 1 > 0.08  # colour bleeding: 12.8 % more light than the grey room
    assert abs(sol.energy.balance_error) < 1e-2
    assert sol.band_apparent_luminance_cd_m2.shape == (3, p.n_patches)
    with_grid = closed_box(rho.tolist())
    with_grid["sensors"] = [
        {"name": "floor", "type": "grid", "surface": "floor", "spacing_m": 1.0, "height_m": 0.8}
    ]
    s = simulate(load_scene(with_grid)).sensors[0]
    assert s.band_illuminance_lx.shape == (3, len(s.points_m))
    np.testing.assert_allclose(Y_WEIGHTS @ s.band_illuminance_lx, s.illuminance_lx, rtol=1e-9)
