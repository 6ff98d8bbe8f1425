"""Room pictures with pyvista, off-screen.

Surfaces are drawn unlit: a pixel's colour comes from the radiosity solution only (the
luminance interpolated to vertices and Gouraud-shaded across triangles), never from a
virtual lamp. Back faces are **culled**: a one-sided surface seen from behind (a wall
between an outside camera and the room) is not drawn, which gives the cut-away; two-sided
surfaces carry a reversed copy of each triangle (see ``mesh``), so both their faces show.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv
import vtk
from matplotlib import font_manager

from ..colour import source_factors
from ..patches import PatchSet
from ..scene import Scene
from .cameras import Camera, ceiling_elements
from .mesh import FacetMesh, facet_mesh, polydata, vertex_patch_pairs
from .tonemap import colour_range, log_average_cd_m2, reinhard, rgb_u8, tone_rgb

LUMINANCE_TITLE = "Luminance [cd/m²]"
BACKGROUND = "white"
FONT_FILE = font_manager.findfont("DejaVu Sans")
"""VTK's built-in Arial draws '[' as '('; the maps' font (shipped with matplotlib) is used
for every text in the renders instead, so "[cd/m²]" reads as written."""
TEXT_COLOUR = "black"
WINDOW_COLOUR = "#1f77b4"
"""Apertures seen edge-on in a plan are drawn as thick lines of this colour (as in maps)."""
BAR_X = 0.84
"""Left edge of the false-colour bar [fraction of the picture width]."""
PARALLEL_SHIFT = 0.14
"""Parallel views with a colour bar move the room left by this much of the half-width."""
TEXT_BOX_OPACITY = 0.85


DISPLAYED = "apparent_luminance_cd_m2"
"""The point array the pictures show: what a viewer in the room sees [cd/m²]."""
BAND_ARRAYS = tuple(f"apparent_luminance_{c}_cd_m2" for c in "rgb")
"""Its colour bands r, g, b [cd/m²], present for a coloured scene (RGB pictures)."""


@dataclass(frozen=True)
class RoomFields:
    """Per-patch values that are drawn and exported, each (n,) for n patches.

    luminance_cd_m2 : reflected luminance B / π [cd/m²]
    apparent_luminance_cd_m2 : what a viewer sees [cd/m²]: B / π, plus for glazing the
        daylight it lets in as a diffuse equivalent (so windows do not render dark)
    irradiance_lx : incident illuminance H [lx]
    exitance_lm_m2 : radiosity B [lm/m²]
    band_apparent_luminance_cd_m2 : (3, n) apparent luminance per colour band r, g, b
        [cd/m²] of a coloured scene (engine/colour.py), or None (grey pictures)
    """

    luminance_cd_m2: np.ndarray
    apparent_luminance_cd_m2: np.ndarray
    irradiance_lx: np.ndarray
    exitance_lm_m2: np.ndarray
    band_apparent_luminance_cd_m2: np.ndarray | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        out = {
            "luminance_cd_m2": self.luminance_cd_m2,
            "apparent_luminance_cd_m2": self.apparent_luminance_cd_m2,
            "irradiance_lx": self.irradiance_lx,
            "exitance_lm_m2": self.exitance_lm_m2,
        }
        if self.band_apparent_luminance_cd_m2 is not None:
            out.update(zip(BAND_ARRAYS, self.band_apparent_luminance_cd_m2, strict=True))
        return out


def room_fields(solution) -> RoomFields:
    """The ``RoomFields`` of a Solution (engine.pipeline).

    A solution without daylight (or whose ``apparent_luminance_cd_m2`` cannot be formed,
    which the property reports as AttributeError) shows its reflected luminance."""
    apparent = getattr(solution, "apparent_luminance_cd_m2", None)
    return RoomFields(
        luminance_cd_m2=np.asarray(solution.luminance_cd_m2, dtype=float),
        apparent_luminance_cd_m2=np.asarray(
            solution.luminance_cd_m2 if apparent is None else apparent, dtype=float
        ),
        irradiance_lx=np.asarray(solution.irradiance_lx, dtype=float),
        exitance_lm_m2=np.asarray(solution.exitance_lm_m2, dtype=float),
        band_apparent_luminance_cd_m2=getattr(solution, "band_apparent_luminance_cd_m2", None),
    )


@dataclass(frozen=True)
class RoomMesh:
    """The drawn room of one PatchSet, before any values: its welded faces
    (``mesh.facet_mesh``) and their (vertex, patch) pairs (``mesh.vertex_patch_pairs``).
    It depends on the patches (and whether the ceiling is hidden) alone, so the views of
    one solution (``render_solution``) share it.

    mesh : the FacetMesh (w welded vertices, f faces)
    pairs : (k, 2) int64 distinct (welded vertex, patch) pairs
    hide_ceiling : whether the ceiling elements were left out
    """

    mesh: FacetMesh
    pairs: np.ndarray
    hide_ceiling: bool = False


def room_mesh(patches: PatchSet, hide_ceiling: bool = False) -> RoomMesh:
    """The ``RoomMesh`` of ``patches`` (without the ceiling for ``hide_ceiling``)."""
    exclude = ceiling_elements(patches) if hide_ceiling else frozenset()
    mesh = facet_mesh(patches, exclude)
    return RoomMesh(mesh, vertex_patch_pairs(mesh), hide_ceiling)


def room_polydata(
    patches: PatchSet,
    fields: RoomFields,
    hide_ceiling: bool = False,
    mesh: RoomMesh | None = None,
) -> pv.PolyData:
    """The room mesh with every ``RoomFields`` array per point (area-weighted, per element
    side) and per cell; ``mesh``: the patches' ``room_mesh(patches, hide_ceiling)`` when
    the caller has it (a fresh PolyData is made from it either way)."""
    if mesh is None:
        mesh = room_mesh(patches, hide_ceiling)
    elif mesh.hide_ceiling != hide_ceiling:
        raise ValueError(f"a room mesh with hide_ceiling={mesh.hide_ceiling}, not {hide_ceiling}")
    return polydata(mesh.mesh, patches.area_m2, fields.arrays(), mesh.pairs)


def tone_map_log_average_cd_m2(patches: PatchSet, fields: RoomFields) -> float:
    """The natural style's adaptation luminance: area-weighted log-average of what is seen
    [cd/m²] (windows included, as a camera's exposure would include them)."""
    return log_average_cd_m2(fields.apparent_luminance_cd_m2, patches.area_m2)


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
    pd.point_data[DISPLAYED] = np.repeat(lum_cd_m2, 4)
    if any(q.colour is not None for q in quads):  # a panel's colour: k_c L (engine/colour.py)
        k = np.array([source_factors(q.colour) for q in quads])
        for band, name in enumerate(BAND_ARRAYS):
            pd.point_data[name] = np.repeat(k[:, band] * lum_cd_m2, 4)
    return pd


def display_linear(pd: pv.PolyData, log_average: float) -> np.ndarray:
    """(w, 3) linear display RGB in [0, 1] per point of ``pd``: the Reinhard display
    luminance of the photometric (Y) luminance, given the colour of the point's bands
    when ``pd`` carries them (``tonemap.tone_rgb``), else grey."""
    y = pd.point_data[DISPLAYED]
    display = reinhard(y, log_average)
    if all(name in pd.point_data for name in BAND_ARRAYS):
        return tone_rgb(display, y, np.column_stack([pd.point_data[n] for n in BAND_ARRAYS]))
    return np.repeat(display[:, None], 3, axis=1)


def natural_rgb(pd: pv.PolyData, log_average: float) -> np.ndarray:
    """(w, 3) uint8 sRGB tone-mapped colour (grey for a grey scene) per point of ``pd``
    (see ``tonemap``)."""
    return rgb_u8(display_linear(pd, log_average))


def font_px(size_at_800: int, height_px: int) -> int:
    """A font size that keeps its share of the picture height (given for 800 px)."""
    return max(8, round(size_at_800 * height_px / 800))


def use_font(prop) -> None:
    """Point a vtkTextProperty at ``FONT_FILE``."""
    prop.SetFontFamily(vtk.VTK_FONT_FILE)
    prop.SetFontFile(FONT_FILE)


def text_box(prop) -> None:
    """Give a vtkTextProperty a white box, so text reads over dark renders too."""
    prop.SetBackgroundColor(1.0, 1.0, 1.0)
    prop.SetBackgroundOpacity(TEXT_BOX_OPACITY)


def fix_fonts(plotter: pv.Plotter) -> None:
    """``FONT_FILE`` and a white text box for every scalar bar's title and labels.

    Each text gets its own box (no frame behind the whole bar: VTK draws that frame
    below the title, which then looked cut off)."""
    for bar in plotter.scalar_bars.values():
        for prop in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
            use_font(prop)
            text_box(prop)
        bar.SetTextPad(2)


def apply_camera(plotter: pv.Plotter, cam: Camera, bar: bool = False) -> None:
    """Set the plotter's camera from a ``Camera``; with ``bar``, a parallel view's room is
    moved left (``PARALLEL_SHIFT``) to leave the colour bar's strip free."""
    c = plotter.camera
    c.position = cam.position_m
    c.focal_point = cam.target_m
    c.up = cam.up
    if cam.parallel:
        plotter.enable_parallel_projection()
        c.parallel_scale = cam.parallel_scale_m
        if bar:
            c.SetWindowCenter(PARALLEL_SHIFT, 0.0)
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
        scalars=DISPLAYED,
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
            "position_x": BAR_X,
            "position_y": 0.06,
            "width": 0.08,
            "height": 0.78,
            "title_font_size": font_px(14, plotter.window_size[1]),
            "label_font_size": font_px(13, plotter.window_size[1]),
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
    text_box(prop)


def draw_outlines(plotter: pv.Plotter, pd: pv.PolyData) -> None:
    """Every element's boundary as thin black lines (walls seen edge-on in a plan)."""
    edges = pd.extract_feature_edges(
        boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False
    )
    if edges.n_cells:
        plotter.add_mesh(edges, color="black", line_width=2, lighting=False)


def draw_windows(plotter: pv.Plotter, pd: pv.PolyData, patches: PatchSet) -> None:
    """Apertures' boundaries as thick blue lines (a plan sees wall windows edge-on)."""
    apertures = [k for k, e in enumerate(patches.elements) if e.kind == "aperture"]
    if not apertures:
        return
    glass = pd.remove_cells(np.flatnonzero(~np.isin(pd.cell_data["element"], apertures)))
    edges = glass.extract_feature_edges(
        boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False
    )
    if edges.n_cells:
        plotter.add_mesh(edges, color=WINDOW_COLOUR, line_width=8, render_lines_as_tubes=True, lighting=False)


def opaque_luminance_cd_m2(patches: PatchSet, luminance_cd_m2: np.ndarray) -> np.ndarray:
    """Patch luminance [cd/m²] of the room's surfaces, apertures (sky seen through glass)
    left out: the false-colour range follows the room, windows clamp to the top colour.
    The same for every view of a solution (it does not depend on what a camera sees)."""
    opaque = np.array([e.kind != "aperture" for e in patches.elements])[patches.element]
    return np.asarray(luminance_cd_m2)[opaque] if opaque.any() else np.asarray(luminance_cd_m2)


def luminance_clim_cd_m2(scene: Scene, patches: PatchSet, fields: RoomFields) -> tuple[float, float]:
    """False-colour range [cd/m²]: ``render.luminance_range_cd_m2`` or the opaque patches'
    (windows, far brighter, clamp to the top colour)."""
    r = scene.render
    lum = opaque_luminance_cd_m2(patches, fields.apparent_luminance_cd_m2)
    return colour_range(lum, r.scale, r.luminance_range_cd_m2)


def render_room(
    scene: Scene,
    patches: PatchSet,
    fields: RoomFields,
    cam: Camera,
    style: str,
    path: Path | None = None,
    *,
    mesh: RoomMesh | None = None,
) -> pv.Plotter:
    """Draw one picture; save it to ``path`` if given. Returns the (open) plotter.

    style : "natural" | "false_color"
    mesh : ``room_mesh(patches, cam.hide_ceiling)`` when the caller has it (the views of
        one solution share it); formed here otherwise
    """
    pd = room_polydata(patches, fields, cam.hide_ceiling, mesh)
    plotter = new_plotter(cam)
    r = scene.render
    log_average = tone_map_log_average_cd_m2(patches, fields)
    lum = luminaire_polydata(scene)
    if style == "natural":
        draw_natural(plotter, pd, log_average)
        if lum is not None:
            draw_natural(plotter, lum, log_average)
        caption = f"{scene.name} - {cam.name}, natural (Reinhard tone map)"
    elif style == "false_color":
        clim = luminance_clim_cd_m2(scene, patches, fields)
        draw_false_colour(plotter, pd, clim, r.scale, r.colormap)
        if lum is not None:
            draw_false_colour(plotter, lum, clim, r.scale, r.colormap, bar=False)
        caption = f"{scene.name} - {cam.name}, luminance ({r.scale} scale)"
    else:
        raise ValueError(f"unknown style {style!r}")
    if cam.plan:
        draw_outlines(plotter, pd)
        draw_windows(plotter, pd, patches)
        draw_north_arrow(plotter, patches, scene.north_deg)
    draw_caption(plotter, caption)
    fix_fonts(plotter)
    apply_camera(plotter, cam, bar=style == "false_color")
    if path is not None:
        plotter.screenshot(str(path))
    return plotter
