"""Room pictures, maps and exports: colour bars read back, round trips, image regression."""

from pathlib import Path

import numpy as np
import pytest
import pyvista as pv
import trimesh
from numpy.testing import assert_allclose

from engine.render import cameras_for, illuminance_map, render_room, render_solution, room_polydata
from engine.render.export import GLTF_FROM_SCENE, vertex_colours_linear_u8, write_glb, write_vtp
from engine.render.maps import grid_lattice, grid_stats, to_plot_xy, vertical_windows
from engine.render.room import LUMINANCE_TITLE, opaque_luminance_cd_m2
from engine.render.tonemap import log_average_cd_m2

from .synthetic import box_scene, synthetic_solution

SIZE = (360, 240)


@pytest.fixture(scope="module")
def solution():
    return synthetic_solution(0.5)


def cams(sol):
    return {c.name: c for c in cameras_for(sol.scene, sol.patches, SIZE)}


def draw(sol, cam, style, path=None, scene=None):
    fields = (sol.luminance_cd_m2, sol.irradiance_lx, sol.exitance_lm_m2)
    return render_room(scene or sol.scene, sol.patches, *fields, cam, style, path)


def test_false_colour_bar_matches_the_data(solution):
    p = draw(solution, cams(solution)["interior"], "false_color")
    try:
        ((title, bar),) = p.scalar_bars.items()
        assert title == LUMINANCE_TITLE == "Luminance [cd/m²]"
        lum = opaque_luminance_cd_m2(solution.patches, solution.luminance_cd_m2)
        assert_allclose(bar.GetLookupTable().GetRange(), (lum.min(), lum.max()), rtol=1e-12)
        assert bar.GetLookupTable().GetScale() == 0  # VTK_SCALE_LINEAR
        assert p.mapper.array_name == "luminance_cd_m2"
    finally:
        p.close()


def test_log_scale_and_given_range(solution):
    scene = box_scene(render={"scale": "log", "luminance_range_cd_m2": [1.0, 1000.0]})
    p = draw(solution, cams(solution)["axonometric"], "false_color", scene=scene)
    try:
        bar = p.scalar_bars[LUMINANCE_TITLE]
        assert_allclose(bar.GetLookupTable().GetRange(), (1.0, 1000.0), rtol=1e-12)
        assert bar.GetLookupTable().GetScale() == 1  # VTK_SCALE_LOG10
    finally:
        p.close()


def test_cut_away_culls_back_faces_and_has_no_black_patches(solution, tmp_path):
    cam = cams(solution)["axonometric"]
    p = draw(solution, cam, "natural", tmp_path / "axo.png")
    try:
        meshes = [a for a in p.actors.values() if isinstance(a, pv.Actor)]
        assert meshes and all(a.prop.culling == "back" for a in meshes)
        # the floor's centre is seen through the culled near walls: its pixel has the
        # floor's own tone-mapped grey, not a wall's and not black
        coord = pv._vtk.vtkCoordinate()
        coord.SetCoordinateSystemToWorld()
        coord.SetValue(2.0, 2.0, 0.0)
        x, y = coord.GetComputedDisplayValue(p.renderer)
        img = p.screenshot(return_img=True)
        pixel = img[img.shape[0] - 1 - y, x].astype(int)
    finally:
        p.close()
    pd = room_polydata(
        solution.patches, solution.luminance_cd_m2, solution.irradiance_lx, solution.exitance_lm_m2
    )
    floor = solution.patches.element_index("floor")
    from engine.render.room import natural_rgb

    rgb = natural_rgb(pd, log_average_cd_m2(solution.luminance_cd_m2, solution.patches.area_m2))
    on_floor = np.flatnonzero(pd.cell_data["element"] == floor)
    grey = rgb[np.unique(pd.faces.reshape(-1, 4)[on_floor, 1:])][:, 0]
    assert grey.min() - 2 <= pixel[0] <= grey.max() + 2
    # no near-black pixel anywhere below the caption
    assert (img[30:].max(axis=-1) < 12).sum() == 0


def test_illuminance_map_colour_bar_title_and_stats(solution):
    sensor = solution.sensors[0]
    m = illuminance_map(sensor, solution.scene)
    df = sensor.daylight_factor_pct
    assert m.quantity == "daylight_factor_pct" and m.unit == "%"
    assert m.colorbar.ax.get_ylabel() == "Daylight factor [%]"
    assert_allclose((m.colorbar.norm.vmin, m.colorbar.norm.vmax), (df.min(), df.max()), rtol=1e-12)
    assert_allclose(
        [m.stats.mean, m.stats.min, m.stats.uniformity],
        [df.mean(), df.min(), df.min() / df.mean()],
        rtol=1e-12,
    )
    title = m.figure.axes[0].get_title()
    assert f"mean {df.mean():.3g} %" in title and f"min/mean {df.min() / df.mean():.2f}" in title
    assert len(m.levels) >= 3 and np.all((m.levels > df.min()) & (m.levels < df.max()))


def test_illuminance_map_in_lx_with_given_range(solution):
    from dataclasses import replace

    sensor = replace(solution.sensors[0], daylight_factor_pct=None)
    scene = box_scene(render={"illuminance_range_lx": [0.0, 1500.0]})
    m = illuminance_map(sensor, scene)
    assert m.colorbar.ax.get_ylabel() == "Illuminance [lx]"
    assert (m.colorbar.norm.vmin, m.colorbar.norm.vmax) == (0.0, 1500.0)


def test_map_geometry_helpers(solution):
    sensor = solution.sensors[0]
    a, b, c = grid_lattice(sensor.grid.ij, to_plot_xy(sensor.grid, sensor.points_m))
    # 0.5 m spacing, first point 0.25 m in from the (0, 0) corner (inset)
    assert_allclose([a, b, c], [[0.25, 0.25], [0.5, 0], [0, 0.5]], atol=1e-9)
    (seg,) = vertical_windows(solution.scene, sensor.grid)
    assert_allclose(sorted(seg[:, 0]), [0.5, 3.5], atol=1e-9)
    assert_allclose(seg[:, 1], [0, 0], atol=1e-9)
    s = grid_stats(np.array([100.0, 200.0, 300.0, np.nan]))
    assert (s.mean, s.min, s.max, s.uniformity) == (200.0, 100.0, 300.0, 0.5)


def test_vtp_round_trip(solution, tmp_path):
    pd = room_polydata(
        solution.patches, solution.luminance_cd_m2, solution.irradiance_lx, solution.exitance_lm_m2
    )
    back = pv.read(write_vtp(pd, tmp_path / "room.vtp"))
    assert (back.n_points, back.n_cells) == (pd.n_points, pd.n_cells)
    assert_allclose(back.points, pd.points, rtol=0, atol=0)
    for name in ("luminance_cd_m2", "irradiance_lx", "exitance_lm_m2"):
        assert_allclose(back.point_data[name], pd.point_data[name], rtol=1e-15)
        assert_allclose(back.cell_data[name], pd.cell_data[name], rtol=1e-15)
    # cell values are the solution's patch values
    assert_allclose(
        back.cell_data["irradiance_lx"], solution.irradiance_lx[back.cell_data["patch"]], rtol=1e-15
    )


def test_glb_round_trip(solution, tmp_path):
    pd = room_polydata(
        solution.patches, solution.luminance_cd_m2, solution.irradiance_lx, solution.exitance_lm_m2
    )
    log_avg = log_average_cd_m2(solution.luminance_cd_m2, solution.patches.area_m2)
    path = write_glb(pd, log_avg, tmp_path / "room.glb")
    loaded = trimesh.load(path, force="mesh", process=False)
    assert len(loaded.vertices) == pd.n_points and len(loaded.faces) == pd.n_cells
    # y-up in the file; rotating back gives the scene coordinates (float32 in glTF)
    assert_allclose(np.asarray(loaded.vertices) @ GLTF_FROM_SCENE, pd.points, atol=1e-5)
    assert np.array_equal(loaded.visual.vertex_colors, vertex_colours_linear_u8(pd, log_avg))


def test_render_solution_writes_every_kind(solution, tmp_path):
    paths = render_solution(solution, tmp_path, size_px=(160, 120))
    names = sorted(p.name for p in paths)
    assert names == sorted(
        [f"view-{v}-{s}.png" for v in ("interior", "axonometric", "plan") for s in ("natural", "false-color")]
        + ["map-workplane.png", "room.vtp", "room.glb"]
    )
    assert all(p.stat().st_size > 0 for p in paths)
    from PIL import Image

    assert Image.open(tmp_path / "view-plan-natural.png").size == (160, 120)
    off = type(solution)(**{**solution.__dict__, "scene": box_scene(render={"enabled": False})})
    assert render_solution(off, tmp_path / "off") == []


@pytest.mark.parametrize(
    ("view", "style"),
    [
        ("interior", "natural"),
        ("interior", "false_color"),
        ("axonometric", "natural"),
        ("axonometric", "false_color"),
        ("plan", "natural"),
        ("plan", "false_color"),
    ],
)
def test_room_pictures_match_references(solution, tmp_path, compare_image, view, style):
    path = tmp_path / f"{view}-{style}.png"
    draw(solution, cams(solution)[view], style, path).close()
    compare_image(f"room-{view}-{style}", path)


def test_map_matches_reference(solution, tmp_path, compare_image):
    m = illuminance_map(solution.sensors[0], solution.scene, dpi=60)
    path = tmp_path / "map.png"
    m.figure.savefig(path)
    compare_image("map-workplane", Path(path))
