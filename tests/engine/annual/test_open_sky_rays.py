"""Path (b)'s rays of the sky coefficients and of point-in-time daylight
(engine/daylight.py ``_open_sky_rays``: the sky and ground seen directly, not through an
opening; docs/annual.md, "Daylight coefficients").

They are settled by a first triangle-only pass, and only the rays that first cross glazing
or a hole without entering an opening are followed by ``trace_transmission``: every ray's
value must be ``trace_transmission(wanted_first=-1)``'s, bit for bit — in a closed room
(all settled by the first pass), on a site with open sky, and in a room whose east window
is crossed from inside without entering an opening (rays followed through it).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from engine.daylight import _open_sky_rays, first_hit, trace_transmission
from engine.pipeline import build_geometry, glazing_tracer
from engine.rooms import sidelit_office
from engine.sampling import Frames, ShiftedSobol
from engine.scene import Scene
from engine.sensors import stacked_sensors

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


def _example(name: str) -> dict:
    doc = copy.deepcopy(json.loads((EXAMPLES / name).read_text()))
    doc["settings"] = {"quality": "draft", "seed": 3}
    return doc


def _east_window_room() -> dict:
    # tests/engine/annual/test_coefficients.py's room: its east window's normal faces out,
    # so rays from inside cross it without entering an opening and leave (path (b))
    doc = sidelit_office(width_m=4.0, depth_m=5.0, window=(0.5, 0.9, 3.5, 2.2), quality="draft", desks=1)
    east = next(s for s in doc["surfaces"] if s["name"] == "east wall")
    east["apertures"] = [
        {
            "name": "east window",
            "material": "glass",
            "vertices": [[4, 1.5, 1.0], [4, 3.5, 1.0], [4, 3.5, 2.0], [4, 1.5, 2.0]],
        }
    ]
    return doc


def _by_definition(ds, points_m, normals, rays, seed):
    """Every ray traced whole: τ where it left without entering an opening, else 0."""
    m = len(points_m)
    samples = ShiftedSobol(rays, 2, m, seed, stream=3)
    idx = np.arange(m)
    dirs = Frames(normals).cosine_directions(idx, *samples.dims(idx, (0, 1))).astype(float)
    origins = np.broadcast_to((points_m + ds.offset_m * normals)[:, None, :], dirs.shape)
    tau, first = trace_transmission(ds, origins.reshape(-1, 3), dirs.reshape(-1, 3), wanted_first=-1)
    return dirs.reshape(-1, 3), np.where(first < 0, tau, 0.0), origins.reshape(-1, 3)


@pytest.mark.parametrize("which", ["sidelit", "site", "east window"])
def test_open_sky_rays_are_trace_transmissions_bit_for_bit(which):
    doc = {
        "sidelit": lambda: _example("sidelit_office.json"),
        "site": lambda: _example("site_office.json"),
        "east window": _east_window_room,
    }[which]()
    scene = Scene.model_validate(doc)
    art = build_geometry(scene, scene.settings.resolved())
    ds = glazing_tracer(scene, art)
    p = art.patches
    pts, nrm, _ = stacked_sensors(art.layouts)
    tris, wants = [], []
    for points, normals, rays in ((p.centroid_m, p.normal, 64), (pts, nrm, 256)):
        dirs, seen = _open_sky_rays(ds, points, normals, rays, 5)
        want_dirs, want, origins = _by_definition(ds, points, normals, rays, 5)
        assert np.array_equal(dirs, want_dirs)
        assert np.array_equal(seen, want)
        tris.append(first_hit(ds, origins, dirs))
        wants.append(want)
    # what each case exercises: no ray leaves the closed office; on the site some leave
    # past everything; in the east-window room some are followed through the window
    tri, want = np.concatenate(tris), np.concatenate(wants)
    if which == "sidelit":
        assert not want.any() and not (tri < 0).any()
    elif which == "site":
        assert (want[tri < 0] == 1.0).all() and (tri < 0).any()
    else:
        followed = (tri >= 0) & ds.crossable[np.maximum(tri, 0)] & (want > 0)
        assert followed.any()
