"""Parametric rooms as scene documents (dicts): for examples, tests and benchmarks."""

from __future__ import annotations


def _quad(a, b, c, d) -> list:
    return [list(map(float, v)) for v in (a, b, c, d)]


def box_surfaces(width_m: float, depth_m: float, height_m: float, material: str = "wall") -> list[dict]:
    """Floor, ceiling and four walls of a box [0, W] × [0, D] × [0, H], all facing in.

    Walls are named by the side they stand on: south (y = 0), north, west (x = 0), east.
    """
    w, d, h = width_m, depth_m, height_m
    mats = material if isinstance(material, dict) else {}

    def m(name):
        return mats.get(name, material if isinstance(material, str) else "wall")

    return [
        {
            "name": "floor",
            "material": m("floor"),
            "vertices": _quad((0, 0, 0), (w, 0, 0), (w, d, 0), (0, d, 0)),
        },
        {
            "name": "ceiling",
            "material": m("ceiling"),
            "vertices": _quad((0, 0, h), (0, d, h), (w, d, h), (w, 0, h)),
        },
        {
            "name": "south wall",
            "material": m("south wall"),
            "vertices": _quad((0, 0, 0), (0, 0, h), (w, 0, h), (w, 0, 0)),
        },
        {
            "name": "north wall",
            "material": m("north wall"),
            "vertices": _quad((0, d, 0), (w, d, 0), (w, d, h), (0, d, h)),
        },
        {
            "name": "west wall",
            "material": m("west wall"),
            "vertices": _quad((0, 0, 0), (0, d, 0), (0, d, h), (0, 0, h)),
        },
        {
            "name": "east wall",
            "material": m("east wall"),
            "vertices": _quad((w, 0, 0), (w, 0, h), (w, d, h), (w, d, 0)),
        },
    ]


def desk_surfaces(name: str, x_m: float, y_m: float, size_m=(1.6, 0.8), height_m: float = 0.75) -> list[dict]:
    """A desk: a two-sided top and a two-sided modesty panel along its far (north) edge."""
    a, b = size_m
    x0, y0, x1, y1, h = x_m, y_m, x_m + a, y_m + b, height_m
    return [
        {
            "name": f"{name} top",
            "material": "desk",
            "two_sided": True,
            "vertices": _quad((x0, y0, h), (x1, y0, h), (x1, y1, h), (x0, y1, h)),
        },
        {
            "name": f"{name} panel",
            "material": "desk",
            "two_sided": True,
            "vertices": _quad((x0, y1, 0.05), (x0, y1, h), (x1, y1, h), (x1, y1, 0.05)),
        },
    ]


def office(
    width_m: float = 6.0,
    depth_m: float = 8.0,
    height_m: float = 3.0,
    panels: tuple[int, int] = (2, 4),
    panel_flux_lm: float = 3600.0,
    desks: int = 2,
    quality: str = "standard",
    patch_size_m: float | None = None,
) -> dict:
    """An office lit by a grid of 0.6 × 0.6 m ceiling panels, with desks and a workplane grid."""
    nx, ny = panels
    luminaires = [
        {
            "name": f"panel {i + 1}-{j + 1}",
            "type": "lambertian_panel",
            "center": [width_m * (i + 0.5) / nx, depth_m * (j + 0.5) / ny, height_m - 0.01],
            "size_m": [0.6, 0.6],
            "normal": [0, 0, -1],
            "flux_lm": panel_flux_lm,
        }
        for i in range(nx)
        for j in range(ny)
    ]
    surfaces = box_surfaces(
        width_m,
        depth_m,
        height_m,
        {
            "floor": "floor",
            "ceiling": "ceiling",
            **{f"{s} wall": "wall" for s in ("south", "north", "west", "east")},
        },
    )
    for k in range(desks):
        x = width_m * (k + 0.5) / desks - 0.8
        surfaces += desk_surfaces(f"desk {k + 1}", x, depth_m * 0.4)
    settings = {"seed": 0, "quality": quality}
    if patch_size_m is not None:
        settings["patch_size_m"] = patch_size_m
    return {
        "name": "office with ceiling panels",
        "materials": {
            "floor": {"reflectance": 0.2},
            "wall": {"reflectance": 0.5},
            "ceiling": {"reflectance": 0.8},
            "desk": {"reflectance": 0.4},
        },
        "surfaces": surfaces,
        "luminaires": luminaires,
        "sensors": [
            {
                "name": "workplane",
                "type": "grid",
                "surface": "floor",
                "height_m": 0.8,
                "spacing_m": 0.5,
                "inset_m": 0.5,
            },
            {
                "name": "desk centres",
                "type": "points",
                "points": [[width_m * (k + 0.5) / desks, depth_m * 0.4 + 0.4, 0.75] for k in range(desks)],
            },
        ],
        "settings": settings,
    }
