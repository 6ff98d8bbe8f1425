"""Room pictures with pyvista, off-screen.

Surfaces are drawn unlit: a pixel's colour comes from the radiosity solution only (the
luminance interpolated to vertices and Gouraud-shaded across triangles), never from a
virtual lamp. Back faces are **culled**: a one-sided surface seen from behind (a wall
between an outside camera and the room) is not drawn, which gives the cut-away; two-sided
surfaces carry a reversed copy of each triangle (see ``mesh``), so both their faces show.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv
import vtk
from matplotlib import font_manager

from ..patches import PatchSet
from ..scene import Scene
from .cameras import Camera, ceiling_elements
from .mesh import facet_mesh, polydata
from .tonemap import colour_range, grey_rgb_u8, log_average_cd_m2, reinhard

LUMINANCE_TITLE = "Luminance [cd/m²]"
BACKGROUND = "white"
FONT_FILE = font_manager.findfont("DejaVu Sans")
"""VTK's built-in Arial draws '[' as '('; the maps' font (shipped with matplotlib) is used
for every text in the renders instead, so "[cd/m²]" reads as written."""
TEXT_COLOUR = "black"


def room_polydata(
    patches: PatchSet,
    luminance_cd_m2: np.ndarray,
    irradiance_lx: np.ndarray,
    exitance_lm_m2: np.ndarray,
    hide_ceiling: bool = False,
) -> pv.PolyData:
    """The room mesh with ``luminance_cd_m2``, ``irradiance_lx`` and ``exitance_lm_m2``
    per point (area-weighted, per element side) and per cell."""
    exclude = ceiling_elements(patches) if hide_ceiling else frozenset()
    mesh = facet_mesh(patches, exclude)
    return polydata(
        mesh,
        patches.area_m2,
        {
            "luminance_cd_m2": luminance_cd_m2,
            "irradiance_lx": irradiance_lx,
            "exitance_lm_m2": exitance_lm_m2,
        },
    )


def luminaire_polydata(scene: Scene) -> pv.PolyData | None:
    """Rectangular Lambertian panels as one-sided quads with their luminance
    L = Φ / (π A) [cd/m²] (``luminance_cd_m2`` per point); None when there are none.

    Point-like luminaires have no area and are not drawn."""
    quads = [lum for lum in scene.luminaires if lum.type == "lambertian_panel"]
    if not quads:
        return None
    points = np.concatenate([lum.corners_m() for lum in quads])
    cells = np.concatenate([[4, 4 * k, 4 * k + 1, 4 * k + 2, 4 * k + 3] for k in range(len(quads))])
    pd = pv.PolyData(points, cells)
    lum_cd_m2 = [q.flux_lm / (np.pi * q.size_m[0] * q.size_m[1]) for q in quads]
    pd.point_data["luminance_cd_m2"] = np.repeat(lum_cd_m2, 4)
    return pd


def natural_rgb(pd: pv.PolyData, log_average: float) -> np.ndarray:
    """(w, 3) uint8 tone-mapped grey per point of ``pd`` (see ``tonemap``)."""
    return grey_rgb_u8(reinhard(pd.point_data["luminance_cd_m2"], log_average))


def font_px(size_at_800: int, height_px: int) -> int:
    """A font size that keeps its share of the picture height (given for 800 px)."""
    return max(8, round(size_at_800 * height_px / 800))


def use_font(prop) -> None:
    """Point a vtkTextProperty at ``FONT_FILE``."""
    prop.SetFontFamily(vtk.VTK_FONT_FILE)
    prop.SetFontFile(FONT_FILE)


def fix_fonts(plotter: pv.Plotter) -> None:
    """Use ``FONT_FILE`` in every scalar bar of the plotter."""
    for bar in plotter.scalar_bars.values():
        use_font(bar.GetTitleTextProperty())
        use_font(bar.GetLabelTextProperty())


def apply_camera(plotter: pv.Plotter, cam: Camera) -> None:
    """Set the plotter's camera from a ``Camera``."""
    c = plotter.camera
    c.position = cam.position_m
    c.focal_point = cam.target_m
    c.up = cam.up
    if cam.parallel:
        plotter.enable_parallel_projection()
        c.parallel_scale = cam.parallel_scale_m
    else:
        c.view_angle = cam.fov_deg
    plotter.reset_camera_clipping_range()


def new_plotter(cam: Camera) -> pv.Plotter:
    plotter = pv.Plotter(off_screen=True, window_size=(cam.width_px, cam.height_px))
    plotter.set_background(BACKGROUND)
    return plotter


def draw_natural(plotter: pv.Plotter, pd: pv.PolyData, log_average: float) -> None:
    """Add the room as tone-mapped grey (per-vertex colours, Gouraud)."""
    plotter.add_mesh(
        pd,
        scalars=natural_rgb(pd, log_average),
        rgb=True,
        lighting=False,
        culling="back",
        interpolate_before_map=True,
        show_scalar_bar=False,
    )


def draw_false_colour(
    plotter: pv.Plotter,
    pd: pv.PolyData,
    clim: tuple[float, float],
    scale: str,
    cmap: str,
    bar: bool = True,
) -> None:
    """Add the room in false-colour luminance with a labelled colour bar."""
    plotter.add_mesh(
        pd,
        scalars="luminance_cd_m2",
        preference="point",
        cmap=cmap,
        clim=clim,
        log_scale=scale == "log",
        lighting=False,
        culling="back",
        interpolate_before_map=True,
        show_scalar_bar=bar,
        scalar_bar_args={
            "title": LUMINANCE_TITLE,
            "fmt": "%.3g",
            "n_labels": 5,
            "color": TEXT_COLOUR,
            "vertical": True,
            "position_x": 0.83,
            "position_y": 0.06,
            "width": 0.1,
            "height": 0.8,
            "title_font_size": font_px(14, plotter.window_size[1]),
            "label_font_size": font_px(13, plotter.window_size[1]),
            "fill": True,
            "background_color": "white",
        },
    )


def draw_north_arrow(plotter: pv.Plotter, patches: PatchSet, north_deg: float) -> None:
    """A 3-D arrow beside the room in the plan, pointing north, labelled N."""
    lo, hi = patches.bounds_m
    size = 0.12 * max(hi[0] - lo[0], hi[1] - lo[1])
    theta = np.radians(north_deg)
    north = np.array([-np.sin(theta), np.cos(theta), 0.0])
    base = np.array([lo[0] - 1.1 * size, hi[1] - 1.2 * size, hi[2]])
    arrow = pv.Arrow(start=base - 0.5 * size * north, direction=north, scale=size)
    plotter.add_mesh(arrow, color="black", lighting=False)
    letter = pv.Text3D("N", depth=0.0, height=0.45 * size, center=base + 0.9 * size * north)
    plotter.add_mesh(letter, color="black", lighting=False)


def draw_caption(plotter: pv.Plotter, text: str) -> None:
    """Black text on a white box at the top left (readable over dark renders too)."""
    size = font_px(10, plotter.window_size[1])
    actor = plotter.add_text(text, position="upper_left", font_size=size, color=TEXT_COLOUR)
    prop = actor.GetTextProperty()
    use_font(prop)
    prop.SetBackgroundColor(1.0, 1.0, 1.0)
    prop.SetBackgroundOpacity(0.85)


def draw_outlines(plotter: pv.Plotter, pd: pv.PolyData) -> None:
    """Every element's boundary as thin black lines (walls seen edge-on in a plan)."""
    edges = pd.extract_feature_edges(
        boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False
    )
    if edges.n_cells:
        plotter.add_mesh(edges, color="black", line_width=2, lighting=False)


def opaque_luminance_cd_m2(patches: PatchSet, luminance_cd_m2: np.ndarray) -> np.ndarray:
    """Patch luminance [cd/m²] of the room's surfaces, apertures (sky seen through glass)
    left out: the false-colour range follows the room, windows clamp to the top colour.
    The same for every view of a solution (it does not depend on what a camera sees)."""
    opaque = np.array([e.kind != "aperture" for e in patches.elements])[patches.element]
    return np.asarray(luminance_cd_m2)[opaque] if opaque.any() else np.asarray(luminance_cd_m2)


def luminance_clim_cd_m2(scene: Scene, patches: PatchSet, luminance_cd_m2: np.ndarray) -> tuple[float, float]:
    """False-colour range [cd/m²]: ``render.luminance_range_cd_m2`` or the opaque patches'."""
    r = scene.render
    return colour_range(opaque_luminance_cd_m2(patches, luminance_cd_m2), r.scale, r.luminance_range_cd_m2)


def render_room(
    scene: Scene,
    patches: PatchSet,
    luminance_cd_m2: np.ndarray,
    irradiance_lx: np.ndarray,
    exitance_lm_m2: np.ndarray,
    cam: Camera,
    style: str,
    path: Path | None = None,
) -> pv.Plotter:
    """Draw one picture; save it to ``path`` if given. Returns the (open) plotter.

    style : "natural" | "false_color"
    """
    pd = room_polydata(patches, luminance_cd_m2, irradiance_lx, exitance_lm_m2, cam.hide_ceiling)
    plotter = new_plotter(cam)
    r = scene.render
    if style == "natural":
        draw_natural(plotter, pd, log_average_cd_m2(luminance_cd_m2, patches.area_m2))
        caption = f"{scene.name} - {cam.name}, natural (Reinhard tone map)"
    elif style == "false_color":
        clim = luminance_clim_cd_m2(scene, patches, luminance_cd_m2)
        draw_false_colour(plotter, pd, clim, r.scale, r.colormap)
        caption = f"{scene.name} - {cam.name}, luminance ({r.scale} scale)"
    else:
        raise ValueError(f"unknown style {style!r}")
    lum = luminaire_polydata(scene)
    if lum is not None:
        if style == "natural":
            draw_natural(plotter, lum, log_average_cd_m2(luminance_cd_m2, patches.area_m2))
        else:
            draw_false_colour(plotter, lum, clim, r.scale, r.colormap, bar=False)
    if cam.plan:
        draw_outlines(plotter, pd)
        draw_north_arrow(plotter, patches, scene.north_deg)
    draw_caption(plotter, caption)
    fix_fonts(plotter)
    apply_camera(plotter, cam)
    if path is not None:
        plotter.screenshot(str(path))
    return plotter
