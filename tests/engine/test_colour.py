"""Colour bands (engine/colour.py, docs/methods.md "Colour"): closed-box truth per band,
multi-bounce colour against the grey equivalent, the grey path unchanged, field errors."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from engine.colour import Y_WEIGHTS, luminance_y, source_factors
from engine.errors import SceneError
from engine.pipeline import simulate, simulate_bands
from engine.rooms import box_surfaces
from engine.scene import load_scene
from engine.solve import jacobi_bands, jacobi_columns, system_matrix
from tests.conftest import scene_dict
from tests.engine.test_scene_validation import untagged
from tests.engine.test_site import partition_scene

FLUX_LM = 3000.0
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def closed_box(material: dict, colour=None) -> dict:
    lum = {
        "name": "p",
        "type": "lambertian_panel",
        "center": [2, 2.5, 2.99],
        "size_m": [0.6, 0.6],
        "flux_lm": FLUX_LM,
    }
    if colour is not None:
        lum["colour"] = colour
    return scene_dict(
        box_surfaces(4.0, 5.0, 3.0),
        materials={"wall": material},
        luminaires=[lum],
        settings={"quality": "draft"},
    )


def band_means_lx(sol) -> np.ndarray:
    """(3,) area-weighted mean illuminance of all surfaces per band [lx], from the result's
    colour section."""
    doc = sol.document
    area = np.array([s["area_m2"] for s in doc["surfaces"]])
    per = np.array([[s["mean_illuminance_lx"][c] for s in doc["colour"]["surfaces"]] for c in "rgb"])
    return per @ area / area.sum()


def test_y_weights_are_the_bt709_luminance_row():
    """ITU-R BT.709-6 item 3.3 / IEC 61966-2-1 eq. 5: Y = 0.2126 R + 0.7152 G + 0.0722 B;
    white (1, 1, 1) has Y = 1, so a grey keeps its value in every band."""
    assert Y_WEIGHTS.tolist() == [0.2126, 0.7152, 0.0722]
    assert luminance_y((1.0, 1.0, 1.0)) == pytest.approx(1.0, abs=1e-15)
    k = source_factors((1.0, 0.5, 0.25))
    assert float(Y_WEIGHTS @ k) == pytest.approx(1.0, abs=1e-15)  # photometric flux kept
    assert k[0] / k[1] == pytest.approx(2.0) and k[1] / k[2] == pytest.approx(2.0)


@pytest.mark.parametrize("colour", [None, [1.0, 0.8, 0.55]])
def test_closed_box_per_band(colour):
    """Closed enclosure: every lumen of band c is absorbed at last, so the mean
    illuminance of band c is E_c = Φ_c / (A (1 − ρ_c)) (the integrating-sphere /
    closed-enclosure identity; Moon 1936; Howell's catalogue closure Σ_j F_ij = 1), with
    Φ_c = k_c Φ and k_c = colour_c / Y(colour). The photometric answer is Σ_c w_c E_c.
    Tolerance 0.1 %, as for the grey box (tests/engine/hemicube/test_pipeline.py: the
    direct light's quadrature error is −3·10⁻⁵)."""
    rho = np.array([0.8, 0.3, 0.2])
    sol = simulate(load_scene(closed_box({"reflectance_rgb": rho.tolist()}, colour)))
    a = sol.patches.area_m2
    k = source_factors(colour)
    expected = k * FLUX_LM / (a.sum() * (1 - rho))
    np.testing.assert_allclose(band_means_lx(sol), expected, rtol=1e-3)
    mean_y = float(a @ sol.irradiance_lx / a.sum())
    assert mean_y == pytest.approx(float(Y_WEIGHTS @ expected), rel=1e-3)
    assert abs(sol.energy.balance_error) < 0.005
    assert sol.energy.emitted_lm == pytest.approx(FLUX_LM, rel=1e-12)  # photometric flux given


def test_red_room_differs_from_its_grey_equivalent_as_multibounce_colour_says():
    """A red room (ρ = 0.8, 0.3, 0.2) under white light against the grey room of the same
    photometric reflectance ρ_Y = Σ w_c ρ_c = 0.3804. Interreflection multiplies each
    band by 1/(1 − ρ_c), which is convex in ρ, so the coloured room is brighter:
    E_red / E_grey = (1 − ρ_Y) Σ_c w_c / (1 − ρ_c) = 1.3070 (closed-box identity, as
    above). A grey engine fed ρ_Y would miss this 31 % entirely. Tolerance 0.2 % (the
    two runs' quadrature errors are the same to first order)."""
    rho = np.array([0.8, 0.3, 0.2])
    rho_y = float(Y_WEIGHTS @ rho)
    red = simulate(load_scene(closed_box({"reflectance_rgb": rho.tolist()})))
    grey = simulate(load_scene(closed_box({"reflectance": rho_y})))
    assert red.scene.materials["wall"].reflectance == pytest.approx(rho_y, abs=1e-15)
    a = red.patches.area_m2
    ratio = float(a @ red.irradiance_lx) / float(a @ grey.irradiance_lx)
    expected = (1 - rho_y) * float(Y_WEIGHTS @ (1 / (1 - rho)))
    assert expected == pytest.approx(1.3070, abs=1e-4)
    assert ratio == pytest.approx(expected, rel=2e-3)


FACING_WINDOW = {
    "name": "facing the window",
    "type": "points",
    "points": [[3.0, 1.0, 1.2]],
    "normals": [[0, -1, 0]],
}
"""A vertical sensor 1 m from the south window, facing it: it sees the ground below the
horizon through the pane (the workplane grid does not, so its externally reflected
component is 0)."""


def _office_with_lamp(rgb: bool) -> dict:
    doc = json.loads((EXAMPLES / "sidelit_office.json").read_text())
    doc["settings"] = {"quality": "draft", "seed": 3}
    doc["luminaires"] = [
        {"name": "lamp", "type": "point", "position": [2.0, 2.5, 2.5], "flux_lm": 2000.0, "group": "g"}
    ]
    if rgb:
        for m in doc["materials"].values():
            m["reflectance_rgb"] = [m.pop("reflectance")] * 3
            if "transmittance" in m:
                m["transmittance_rgb"] = [m.pop("transmittance")] * 3
        doc["luminaires"][0]["colour"] = [0.7, 0.7, 0.7]
        doc["sky"]["colour"] = [0.3, 0.3, 0.3]
    return doc


def test_grey_bands_give_the_grey_numbers():
    """A scene whose every band is equal (grey RGB materials, grey source colours) solved
    band by band (``simulate_bands``) gives the grey path's numbers to 1e-12: sensors,
    DF and its components, each group's part, patch irradiance, the energy balance. The
    same document through ``simulate`` takes the grey path and is bit-for-bit equal."""
    grey = simulate(load_scene(_office_with_lamp(False)))
    scene = load_scene(_office_with_lamp(True))
    bands = simulate_bands(scene)
    np.testing.assert_allclose(bands.irradiance_lx, grey.irradiance_lx, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(bands.exitance_lm_m2, grey.exitance_lm_m2, rtol=1e-12, atol=1e-12)
    for s, g in zip(bands.sensors, grey.sensors, strict=True):
        for name in (
            "illuminance_lx",
            "noise_lx",
            "daylight_factor_pct",
            "sky_component_pct",
            "externally_reflected_component_pct",
            "internally_reflected_component_pct",
            "daylight_lx",
        ):
            np.testing.assert_allclose(getattr(s, name), getattr(g, name), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(s.luminaire_groups_lx["g"], g.luminaire_groups_lx["g"], rtol=1e-12)
        np.testing.assert_allclose(s.band_illuminance_lx, np.stack([g.illuminance_lx] * 3), rtol=1e-12)
    assert bands.energy.balance_error == pytest.approx(grey.energy.balance_error, abs=1e-12)
    assert bands.energy.absorbed_lm == pytest.approx(grey.energy.absorbed_lm, rel=1e-12)
    same = simulate(scene)
    assert "colour" not in same.document
    assert np.array_equal(same.irradiance_lx, grey.irradiance_lx)
    assert [s.illuminance_lx.tolist() for s in same.sensors] == [
        s.illuminance_lx.tolist() for s in grey.sensors
    ]


def test_sky_colour_keeps_the_daylight_factor_and_tints_the_bands():
    """A sky colour is a chromaticity: normalised so that the photometric horizontal
    illuminance given stays the photometric quantity, it leaves every photometric output
    of a grey room unchanged (DF, lx: 1e-9) and scales band c by k_c exactly."""
    doc = _office_with_lamp(False)
    doc["sensors"].append(FACING_WINDOW)
    grey = simulate(load_scene(doc))
    doc = copy.deepcopy(doc)
    doc["sky"]["colour"] = [0.6, 0.8, 1.0]
    doc["luminaires"][0]["colour"] = [1.0, 0.8, 0.6]
    blue = simulate(load_scene(doc))
    k_sky, k_lamp = source_factors([0.6, 0.8, 1.0]), source_factors([1.0, 0.8, 0.6])
    for s, g in zip(blue.sensors, grey.sensors, strict=True):
        np.testing.assert_allclose(s.illuminance_lx, g.illuminance_lx, rtol=1e-9)
        np.testing.assert_allclose(s.daylight_factor_pct, g.daylight_factor_pct, rtol=1e-9)
        for part in (
            "sky_component_pct",
            "externally_reflected_component_pct",
            "internally_reflected_component_pct",
        ):
            np.testing.assert_allclose(getattr(s, part), getattr(g, part), rtol=1e-9, err_msg=part)
        expected = k_sky[:, None] * g.daylight_lx + k_lamp[:, None] * g.luminaire_groups_lx["g"]
        np.testing.assert_allclose(s.band_illuminance_lx, expected, rtol=1e-9)


def test_tinted_pane_per_band():
    """A lamp behind a tinted partition pane (black rooms: only the direct part, E = τ I
    cos θ / d² through a constant-τ pane; tests/engine/test_site.py): band c receives
    τ_c / τ_open of the open-opening value, each band with its own form factors."""
    open_doc = partition_scene(False)
    tinted = partition_scene(True)
    tau = [0.7, 0.5, 0.2]
    tinted["materials"]["glass"] = {"reflectance": 0.0, "transmittance_rgb": tau}
    open_sol = simulate(load_scene(open_doc))
    sol = simulate(load_scene(tinted))
    assert sol.document["counts"]["geometries"] == 3
    e_open = open_sol.sensors[0].illuminance_lx
    np.testing.assert_allclose(sol.sensors[0].band_illuminance_lx, np.outer(tau, e_open), rtol=1e-6)
    assert abs(sol.energy.balance_error) < 0.01


def test_colour_bleeding_onto_a_white_wall():
    """A white room with a saturated red floor (ρ = 0.9, 0.05, 0.05): light reflected by
    the floor is red, so the white walls' red band exceeds their green band. Their
    ratio must lie between 1 (no bleeding) and the floor's own ratio 18; the ceiling,
    seeing the floor most, bleeds more than a wall."""
    doc = closed_box({"reflectance": 0.7})
    doc["materials"]["red"] = {"reflectance_rgb": [0.9, 0.05, 0.05]}
    for s in doc["surfaces"]:
        if s["name"] == "floor":
            s["material"] = "red"
    sol = simulate(load_scene(doc))
    lum = {(s["name"], s["side"]): s["mean_luminance_cd_m2"] for s in sol.document["colour"]["surfaces"]}
    ratio = {name: v["r"] / v["g"] for (name, _), v in lum.items()}
    walls = [n for n in ratio if n.endswith("wall")]
    assert walls
    for n in walls:
        assert 1.1 < ratio[n] < 18
    assert ratio["ceiling"] > max(ratio[n] for n in walls)
    # the RGB picture's vertex colours carry it (engine/render/room.py)
    from engine.render.room import natural_rgb, room_fields, room_polydata, tone_map_log_average_cd_m2

    fields = room_fields(sol)
    pd = room_polydata(sol.patches, fields)
    rgb = natural_rgb(pd, tone_map_log_average_cd_m2(sol.patches, fields)).astype(int)
    assert rgb.shape == (pd.n_points, 3)
    assert np.mean(rgb[:, 0] > rgb[:, 1] + 5) > 0.9  # every surface is reddish


def test_jacobi_bands_is_jacobi_columns_per_band():
    """The multi-reflectance block Jacobi against one ``jacobi_columns`` per band on
    I − diag(ρ_c) K (random 300-patch sparse K with row sums < 1, seeded): 1e-12."""
    rng = np.random.default_rng(7)
    n = 300
    k = sp.random(n, n, density=0.05, random_state=11, format="csr")
    k = sp.diags(0.95 / np.asarray(k.sum(axis=1)).ravel()) @ k
    rho = rng.uniform(0.05, 0.9, size=(n, 3))
    e0 = rng.uniform(0, 100, size=(n, 2))
    cols = [(c, g) for c in range(3) for g in range(2)]
    rhs = np.stack([rho[:, c] * e0[:, g] for c, g in cols], axis=1)
    together = jacobi_bands(k.tocsr(), rho[:, [c for c, _ in cols]], rhs, 1e-10, 10_000)
    for j, ((c, _), res) in enumerate(zip(cols, together, strict=True)):
        alone = jacobi_columns(system_matrix(k.tocsr(), rho[:, c]), rhs[:, [j]], 1e-10, 10_000)[0]
        np.testing.assert_allclose(res.exitance_lm_m2, alone.exitance_lm_m2, rtol=1e-12, atol=1e-12)
        assert res.iterations == alone.iterations


@pytest.mark.parametrize(
    ("edit", "path"),
    [
        (
            lambda d: d["materials"]["wall"].update(reflectance_rgb=[0.5, 1.5, 0.5]),
            ("materials", "wall", "reflectance_rgb", 1),
        ),
        (
            lambda d: d["materials"]["wall"].update(reflectance_rgb=[0.5, -0.1, 0.5]),
            ("materials", "wall", "reflectance_rgb", 1),
        ),
        (
            lambda d: d["materials"].update(
                wall={"reflectance_rgb": [0.5, 0.5, 0.6], "transmittance_rgb": [0.1, 0.1, 0.5]}
            ),
            ("materials", "wall", "reflectance_rgb", 2),
        ),
        (
            lambda d: d["materials"]["wall"].update(reflectance_rgb=[0.5, 0.5, 0.6]),
            ("materials", "wall", "reflectance"),
        ),
        (lambda d: d["luminaires"][0].update(colour=[0.0, 0.0, 0.0]), ("luminaires", 0, "colour")),
        (lambda d: d["luminaires"][0].update(colour=[1.0, 2.0, 0.0]), ("luminaires", 0, "colour", 1)),
    ],
)
def test_bad_colours_name_the_field(edit, path):
    doc = copy.deepcopy(closed_box({"reflectance": 0.5}))
    edit(doc)
    with pytest.raises(SceneError) as err:
        load_scene(json.dumps(doc))
    assert untagged(err.value.path)[: len(path)] == path


def test_one_colour_per_luminaire_group():
    doc = closed_box({"reflectance": 0.5}, colour=[1.0, 0.5, 0.5])
    second = dict(doc["luminaires"][0], name="q", center=[1, 1, 2.99], colour=[0.5, 0.5, 1.0], group="p")
    doc["luminaires"].append(second)
    with pytest.raises(SceneError) as err:
        load_scene(doc)
    assert tuple(err.value.path) == ("luminaires", 1, "colour")
    second["colour"] = [0.5, 0.25, 0.25]  # the same chromaticity, scaled: accepted
    load_scene(doc)


def test_natural_picture_of_a_red_room_is_red(tmp_path):
    """The drawn picture (VTK off-screen) of the red room: its lit pixels are red, not
    grey (the room's band luminances through the tone map, engine/render/room.py)."""
    from PIL import Image

    from engine.render import cameras_for, render_room, room_fields

    sol = simulate(load_scene(closed_box({"reflectance_rgb": [0.8, 0.3, 0.2]})))
    cam = cameras_for(sol.scene, sol.patches, (160, 120))[0]
    path = tmp_path / "view.png"
    render_room(sol.scene, sol.patches, room_fields(sol), cam, "natural", path).close()
    px = np.asarray(Image.open(path).convert("RGB"), dtype=int).reshape(-1, 3)
    lit = px[px.sum(axis=1) > 60]
    assert len(lit) > 0.3 * len(px)
    assert np.median(lit[:, 0] - lit[:, 1]) > 40


def test_sensor_csv_and_result_carry_the_bands(tmp_path):
    """CSV columns illuminance_{r,g,b}_lx and the result's band_illuminance_lx hold the
    bands; their Y combination is the photometric column (1e-12 in the result; the CSV
    rounds to 6 digits)."""
    from engine.outputs import write_outputs

    doc = closed_box({"reflectance_rgb": [0.8, 0.3, 0.2]})
    doc["sensors"] = [{"name": "pts", "type": "points", "points": [[2, 2.5, 0.8], [1, 1, 0.8]]}]
    sol = simulate(load_scene(doc))
    s = sol.document["sensors"][0]
    bands = np.array([s["band_illuminance_lx"][c] for c in "rgb"])
    np.testing.assert_allclose(Y_WEIGHTS @ bands, s["illuminance_lx"], rtol=1e-12)
    write_outputs(sol, tmp_path, pictures=False)
    rows = (tmp_path / "sensors_pts.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert head[-3:] == ["illuminance_r_lx", "illuminance_g_lx", "illuminance_b_lx"]
    first = np.array([float(x) for x in rows[1].split(",")])
    assert first[-3:] @ Y_WEIGHTS == pytest.approx(first[6], rel=1e-5)


@pytest.mark.parametrize("solver", ["gauss_seidel", "southwell", "direct"])
def test_every_solver_solves_the_bands(solver):
    """The other solvers solve band by band (``solve_components``): the same answer as
    the block Jacobi within their common tolerance (a relative residual of 1e-6 in the
    2-norm; elementwise that allows a few 1e-5, so 5e-5 here: Southwell's worst is 1.4e-5)."""
    doc = closed_box({"reflectance_rgb": [0.8, 0.3, 0.2]}, colour=[1.0, 0.8, 0.55])
    ref = simulate(load_scene(doc))
    doc["settings"]["solver"] = solver
    sol = simulate(load_scene(doc))
    np.testing.assert_allclose(
        sol.band_apparent_luminance_cd_m2, ref.band_apparent_luminance_cd_m2, rtol=5e-5
    )


def _daylight_direct(sky_lx: float, ground_via: float, ground_cd_m2: float):
    from engine.daylight import DaylightDirect

    one = np.ones(2)
    return DaylightDirect(
        sky_via_lx=sky_lx * one,
        sky_open_lx=0 * one,
        ground_via=ground_via * one,
        ground_open=0 * one,
        sun_lx=0 * one,
        sun_via_lx=0 * one,
        noise_lx=0 * one,
        ground_sky_cd_m2=ground_cd_m2,
        ground_sun_cd_m2=0.0,
    )


def test_band_and_photometric_ground_light_is_luminance_times_paths():
    """The ground's light at a point is L_g × G (G: paths per unit ground luminance, lx per
    cd/m²). A band of a sky k_c times as bright has k_c × that (not k_c²: G is geometry), and
    the photometric combination of bands whose panes differ (G_c differs) is Σ_c w_c L_c G_c,
    computed here by hand."""
    from engine.colour import combine

    white = _daylight_direct(sky_lx=100.0, ground_via=0.02, ground_cd_m2=500.0)
    for k in (0.5, 1.3):
        band = combine([white], [k])
        np.testing.assert_allclose(band.ground_lx, k * 0.02 * 500.0, rtol=1e-12)
        np.testing.assert_allclose(band.sky_lx, k * 100.0, rtol=1e-12)
    bands = [_daylight_direct(100.0, g, lum) for g, lum in ((0.03, 400.0), (0.02, 500.0), (0.005, 700.0))]
    y = combine(bands, list(Y_WEIGHTS))
    expected = 0.2126 * 0.03 * 400.0 + 0.7152 * 0.02 * 500.0 + 0.0722 * 0.005 * 700.0
    np.testing.assert_allclose(y.ground_lx, expected, rtol=1e-12)
    np.testing.assert_allclose(y.sky_lx, 100.0, rtol=1e-12)


def test_coloured_sky_through_a_tinted_pane_combines_the_bands_ground_light():
    """Sky colour k_c and a tinted window τ_c together: the photometric externally
    reflected component is Σ_c w_c k_c ERC_c, ERC_c that of the grey scene whose window has
    τ_c (the ground's light is L_g,c × G_c, G_c through the band's pane; the same seed gives
    the same rays in every run)."""
    tau = [0.8, 0.6, 0.3]
    sky_rgb = [0.6, 0.8, 1.0]
    doc = _office_with_lamp(False)
    doc["luminaires"] = []
    doc["sensors"].append(FACING_WINDOW)
    glass = next(k for k, m in doc["materials"].items() if m.get("transmittance", 0) > 0)
    per_band = []
    for t in tau:
        grey = copy.deepcopy(doc)
        grey["materials"][glass]["transmittance"] = t
        per_band.append(simulate(load_scene(grey)).sensors[-1].externally_reflected_component_pct)
    doc["materials"][glass].pop("transmittance")
    doc["materials"][glass]["transmittance_rgb"] = tau
    doc["sky"]["colour"] = sky_rgb
    sol = simulate(load_scene(doc))
    k = source_factors(sky_rgb)
    expected = sum(w * kc * e for w, kc, e in zip(Y_WEIGHTS, k, per_band, strict=True))
    assert expected[0] > 1.0  # the ground seen through the pane: a few % of the outdoor lx
    np.testing.assert_allclose(sol.sensors[-1].externally_reflected_component_pct, expected, rtol=1e-9)
