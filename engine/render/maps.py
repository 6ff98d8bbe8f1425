"""Illuminance (or daylight-factor) maps of grid sensor sets, with matplotlib (Agg, no pyplot).

Each grid point is drawn as the cell of side ``spacing_m`` around it (the value a meter
at that point reads; no smoothing that would invent values between points), with isolux
(iso-DF) contour lines through the point values, labelled; the heatmap is clipped to the
surface outline. Openings of the gridded surface are dashed; apertures in walls standing
on the grid's plane (windows) are drawn as thick blue lines where they meet the plan.

A horizontal grid is drawn in world coordinates (x, y [m]) with a north arrow; any other
grid in its plane frame (u, v [m]).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colorbar import Colorbar
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch
from matplotlib.path import Path as MplPath
from matplotlib.ticker import LogLocator, MaxNLocator

from ..scene import Scene
from .tonemap import colour_range

WINDOW_COLOUR = "#1f77b4"
DF_LEVELS_PCT = (0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0)
"""Iso-DF contour levels [%]: the usual design thresholds (BS 8206-2 / BRE: 1 %, 2 %
average "adequately daylit", 5 % "well daylit"; EN 17037 targets around 2-3 %), so a
side-lit room's steep fall-off shows where the room crosses them."""
MAP_SIZE_PX = (1125, 900)
MIN_MAP_WIDTH_IN = 5.4
"""Narrowest map [in] (room for a two-line title in 10 pt), unless size_px is narrower."""


@dataclass(frozen=True)
class GridStats:
    """mean, min, max in the map's unit; uniformity U0 = min / mean [-]."""

    mean: float
    min: float
    max: float
    uniformity: float


@dataclass(frozen=True)
class IlluminanceMap:
    """A drawn map: the figure and what it shows (for checks)."""

    figure: Figure
    colorbar: Colorbar
    quantity: str  # "illuminance_lx" | "daylight_factor_pct"
    unit: str
    stats: GridStats
    levels: np.ndarray


def grid_stats(values: np.ndarray) -> GridStats:
    """Mean, minimum, maximum and uniformity (min/mean) of finite values."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    mean = float(v.mean())
    lo = float(v.min())
    return GridStats(mean=mean, min=lo, max=float(v.max()), uniformity=lo / mean if mean > 0 else 0.0)


def is_horizontal(normal: np.ndarray, tol: float = 1e-6) -> bool:
    """True if the plane's normal is ±z (a floor or a work plane)."""
    return abs(abs(float(np.asarray(normal)[2])) - 1.0) < tol


def to_plot_xy(grid, points_m: np.ndarray) -> np.ndarray:
    """(k, 3) world points [m] -> (k, 2) plot coordinates [m]: world x, y on a horizontal
    grid, the grid frame's (u, v) otherwise."""
    p = np.asarray(points_m, dtype=float)
    return p[:, :2].copy() if is_horizontal(grid.frame.normal) else grid.frame.to_2d(p)


def outline_to_plot_xy(grid, outline_2d_m: np.ndarray) -> np.ndarray:
    """(m, 2) frame coordinates [m] -> (m, 2) plot coordinates [m]."""
    return to_plot_xy(grid, grid.frame.to_3d(np.asarray(outline_2d_m, dtype=float)))


def grid_lattice(ij: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares affine map (row i, column j) -> plot xy: xy ≈ a + j·b + i·c.

    ij : (k, 2) int, xy : (k, 2) [m]; returns a, b, c each (2,) [m].
    Needs no complete grid, only three non-collinear points (else a step of 1 m is assumed
    along the missing direction).
    """
    i = ij[:, 0].astype(float)
    j = ij[:, 1].astype(float)
    design = np.column_stack([np.ones_like(i), j, i])
    coef, *_ = np.linalg.lstsq(design, xy, rcond=None)
    a, b, c = coef
    if np.linalg.norm(b) < 1e-12:
        b = np.array([1.0, 0.0]) if np.linalg.norm(c) < 1e-12 else np.array([c[1], -c[0]])
    if np.linalg.norm(c) < 1e-12:
        c = np.array([-b[1], b[0]])
    return a, b, c


def lattice_xy(a, b, c, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plot coordinates (X, Y), each shaped (len(rows), len(cols)), of fractional (i, j)."""
    jj, ii = np.meshgrid(cols, rows)
    return a[0] + jj * b[0] + ii * c[0], a[1] + jj * b[1] + ii * c[1]


def grid_array(values: np.ndarray, ij: np.ndarray, shape: tuple[int, int]) -> np.ma.MaskedArray:
    """(rows, cols) masked array of point values; cells without a point are masked."""
    z = np.full(shape, np.nan)
    z[ij[:, 0], ij[:, 1]] = values
    return np.ma.masked_invalid(z)


def contour_levels(
    lo: float, hi: float, scale: str, n: int = 8, quantity: str = "illuminance_lx"
) -> np.ndarray:
    """Contour levels inside (lo, hi): ``DF_LEVELS_PCT`` for a daylight factor, 'nice'
    round values (1-2-5 per decade on a log scale) for illuminance, not within 2 % of
    the range's ends (there a level only rings one grid point with a dot-sized contour)."""
    if quantity == "daylight_factor_pct":
        levels = np.asarray(DF_LEVELS_PCT)
        return levels[(levels > lo) & (levels < hi)]
    if scale == "log":
        levels = LogLocator(base=10, subs=(1.0, 2.0, 5.0)).tick_values(lo, hi)
    else:
        levels = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    f = np.log10 if scale == "log" and lo > 0 else (lambda x: np.asarray(x, dtype=float))
    margin = 0.02 * (f(hi) - f(lo))
    return levels[(f(levels) > f(lo) + margin) & (f(levels) < f(hi) - margin)]


def vertical_windows(scene: Scene, grid) -> list[np.ndarray]:
    """Apertures in planes perpendicular to the grid's, each as its (2, 2) plot-coordinate
    extent segment (where a window wall meets the plan)."""
    n = np.asarray(grid.frame.normal)
    out = []
    for s in scene.surfaces:
        for a in s.apertures:
            v = np.asarray(a.vertices, dtype=float)
            nv = np.cross(v[1] - v[0], v[2] - v[0])
            if np.linalg.norm(nv) == 0 or abs(nv @ n) / np.linalg.norm(nv) > 0.1:
                continue
            xy = to_plot_xy(grid, v)
            d = xy - xy.mean(axis=0)
            axis = np.linalg.svd(d, full_matrices=False)[2][0]
            t = d @ axis
            out.append(xy.mean(axis=0) + np.outer([t.min(), t.max()], axis))
    return out


def _outline_path(polys: list[np.ndarray]) -> MplPath:
    verts, codes = [], []
    for p in polys:
        p = np.asarray(p, dtype=float)
        verts.extend([*p, p[0]])
        codes.extend([MplPath.MOVETO] + [MplPath.LINETO] * (len(p) - 1) + [MplPath.CLOSEPOLY])
    return MplPath(np.asarray(verts), codes)


def map_figsize_in(extent_m: np.ndarray, size_px: tuple[int, int], dpi: int) -> tuple[float, float]:
    """Figure size [in]: ``size_px`` tall, and as wide as the plot's aspect needs (plot,
    labels, colour bar and north arrow), at most ``size_px`` wide.

    extent_m : (2,) the plot's width and height [m]
    """
    w_in, h_in = size_px[0] / dpi, size_px[1] / dpi
    plot_h_in = 0.72 * h_in
    aspect = float(extent_m[0]) / max(float(extent_m[1]), 1e-9)
    needed_in = plot_h_in * aspect + 2.7
    return (min(w_in, max(needed_in, MIN_MAP_WIDTH_IN)), h_in)


def north_arrow_rect(fig: Figure, ax: Axes, size_in: float = 0.75) -> tuple[float, float, float, float]:
    """(left, bottom, width, height) in figure fractions for the north arrow: just left of
    the plot's labels at its top when there is room, else the figure's top left corner.
    Runs the figure's layout first, so the plot's position is final."""
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
    w_in, h_in = fig.get_size_inches()
    w, h = size_in / w_in, size_in / h_in
    box = ax.get_tightbbox(fig.canvas.get_renderer()).transformed(fig.transFigure.inverted())
    top = ax.get_position().y1
    if box.x0 - w - 0.01 > 0:
        return (box.x0 - w - 0.01, top - h, w, h)
    return (0.005, 1.0 - h - 0.005, w, h)


def draw_north_arrow(fig: Figure, ax_map: Axes, north_deg: float) -> None:
    """A north arrow in a small equal-aspect inset beside the map (see north_arrow_rect)."""
    ax = fig.add_axes(north_arrow_rect(fig, ax_map))
    ax.set_aspect("equal")
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.axis("off")
    t = np.radians(north_deg)
    d = np.array([-np.sin(t), np.cos(t)])
    ax.annotate("", xy=0.6 * d, xytext=-0.6 * d, arrowprops={"arrowstyle": "-|>", "lw": 2, "color": "k"})
    ax.text(*(0.95 * d), "N", ha="center", va="center", fontsize=11, fontweight="bold")


def illuminance_map(
    sensor, scene: Scene, dpi: int = 150, size_px: tuple[int, int] = MAP_SIZE_PX
) -> IlluminanceMap:
    """Draw one grid sensor set: heatmap, isolines with labels, colour bar, outline, title.

    sensor : a SensorResult with ``grid`` set; shows daylight factor [%] with iso-DF
    contours when ``daylight_factor_pct`` is present, illuminance [lx] with isolux
    contours otherwise.
    size_px : (width, height) of the saved picture [px] at ``dpi``
    """
    grid = sensor.grid
    if sensor.daylight_factor_pct is not None:
        values, quantity, unit, label = (
            sensor.daylight_factor_pct,
            "daylight_factor_pct",
            "%",
            "Daylight factor [%]",
        )
        given = None
    else:
        values, quantity, unit, label = (
            sensor.illuminance_lx,
            "illuminance_lx",
            "lx",
            "Illuminance [lx]",
        )
        given = scene.render.illuminance_range_lx
    values = np.asarray(values, dtype=float)
    scale = scene.render.scale
    lo, hi = colour_range(values, scale, given)
    norm = LogNorm(lo, hi) if scale == "log" else Normalize(lo, hi)

    ij = np.asarray(grid.ij, dtype=np.int64)
    a, b, c = grid_lattice(ij, to_plot_xy(grid, sensor.points_m))
    rows, cols = grid.shape
    xe, ye = lattice_xy(a, b, c, np.arange(rows + 1) - 0.5, np.arange(cols + 1) - 0.5)
    xc, yc = lattice_xy(a, b, c, np.arange(rows), np.arange(cols))
    z = grid_array(values, ij, (rows, cols))

    outlines = [outline_to_plot_xy(grid, o) for o in grid.outline_2d_m]
    drawn = np.vstack([np.column_stack([xe.ravel(), ye.ravel()]), *outlines])
    extent_m = np.ptp(drawn, axis=0)
    fig = Figure(figsize=map_figsize_in(extent_m, size_px, dpi), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax: Axes = fig.add_subplot()
    mesh = ax.pcolormesh(xe, ye, z, cmap=scene.render.colormap, norm=norm, shading="flat")
    if outlines:
        clip = PathPatch(_outline_path(outlines), transform=ax.transData, facecolor="none", edgecolor="none")
        ax.add_patch(clip)
        mesh.set_clip_path(clip)
    levels = contour_levels(lo, hi, scale, quantity=quantity)
    if len(levels) and min(rows, cols) >= 2:
        cs = ax.contour(xc, yc, z, levels=levels, colors="white", linewidths=0.9, norm=norm)
        cs.set_path_effects([patheffects.withStroke(linewidth=2.4, foreground="0.1")])
        for text in ax.clabel(cs, fmt="%g", fontsize=8, inline=True, colors="0.1"):
            text.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 0.5})
    for k, o in enumerate(outlines):
        closed = np.vstack([o, o[:1]])
        ax.plot(
            closed[:, 0],
            closed[:, 1],
            color="k",
            lw=1.6 if k == 0 else 1.0,
            ls="-" if k == 0 else "--",
        )
    for seg in vertical_windows(scene, grid):
        ax.plot(seg[:, 0], seg[:, 1], color=WINDOW_COLOUR, lw=5, solid_capstyle="butt", label="window")
    if ax.get_legend_handles_labels()[0]:
        handles, labels = ax.get_legend_handles_labels()
        fig.legend(handles[:1], labels[:1], loc="outside lower left", fontsize=8, frameon=False)
    cbar = fig.colorbar(mesh, ax=ax, label=label, shrink=0.9)
    ax.set_aspect("equal")
    horizontal = is_horizontal(grid.frame.normal)
    ax.set_xlabel("x [m]" if horizontal else "u [m]")
    ax.set_ylabel("y [m]" if horizontal else "v [m]")
    ax.margins(0.04)
    stats = grid_stats(values)
    fig.suptitle(map_title(sensor.name, label, unit, grid.surface, stats), fontsize=10)
    if horizontal:
        draw_north_arrow(fig, ax, scene.north_deg)
    return IlluminanceMap(fig, cbar, quantity, unit, stats, np.asarray(levels))


def map_title(name: str, label: str, unit: str, surface: str, stats: GridStats) -> str:
    """Two lines: what is shown where; mean, minimum [unit] and uniformity U0 = min/mean."""
    quantity = label.split(" [")[0].lower()
    return (
        f"{name}: {quantity} [{unit}] on '{surface}'\n"
        f"mean {stats.mean:.3g} {unit}, min {stats.min:.3g} {unit}, "
        f"uniformity U0 = min/mean {stats.uniformity:.2f}"
    )


def save_map(m: IlluminanceMap, path: Path) -> Path:
    m.figure.savefig(path)
    return path
