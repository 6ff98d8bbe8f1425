"""The room mesh formed once per solution (engine.render.room.RoomMesh) draws the same
pictures as a mesh formed per view, and its vertex pairs are numpy's row-wise unique."""

import numpy as np
import pytest
from PIL import Image

from engine.outputs import file_stem
from engine.render import (
    cameras_for,
    render_room,
    render_solution,
    room_fields,
    room_mesh,
    room_polydata,
    slug,
)
from engine.render.mesh import facet_mesh, vertex_patch_pairs, vertex_values

from .synthetic import synthetic_solution

SIZE = (240, 160)


@pytest.fixture(scope="module")
def solution():
    return synthetic_solution(0.5)


def test_vertex_patch_pairs_are_the_sorted_distinct_rows():
    sol = synthetic_solution(0.5)
    mesh = facet_mesh(sol.patches)
    rows = np.column_stack([mesh.faces.ravel(), np.repeat(mesh.face_patch, 3)])
    reference = np.unique(rows, axis=0)  # numpy's own row-wise unique, sorted
    assert np.array_equal(vertex_patch_pairs(mesh), reference)
    assert len(reference) < len(rows)  # there were repeated pairs to drop


def test_vertex_values_with_shared_pairs_are_bit_for_bit_the_fresh_ones(solution):
    mesh = facet_mesh(solution.patches)
    values = np.asarray(solution.irradiance_lx, dtype=float)
    fresh = vertex_values(mesh, solution.patches.area_m2, values)
    shared = vertex_values(mesh, solution.patches.area_m2, values, vertex_patch_pairs(mesh))
    assert fresh.tobytes() == shared.tobytes()


def test_a_reused_room_mesh_draws_the_same_picture_as_a_fresh_one(solution, tmp_path):
    fields = room_fields(solution)
    meshes = {h: room_mesh(solution.patches, h) for h in (False, True)}
    cams = cameras_for(solution.scene, solution.patches, SIZE)
    assert {c.hide_ceiling for c in cams} == {False, True}  # both meshes are exercised
    for k, cam in enumerate(cams):
        for style in ("natural", "false_color"):
            fresh, reused = tmp_path / f"fresh-{k}-{style}.png", tmp_path / f"reused-{k}-{style}.png"
            render_room(solution.scene, solution.patches, fields, cam, style, fresh).close()
            render_room(
                solution.scene, solution.patches, fields, cam, style, reused, mesh=meshes[cam.hide_ceiling]
            ).close()
            a, b = (np.asarray(Image.open(p)) for p in (fresh, reused))
            assert a.shape == b.shape and np.array_equal(a, b), (cam.name, style)
    # the PolyData made from a shared mesh carries the same arrays, to the bit
    pd_fresh = room_polydata(solution.patches, fields)
    pd_shared = room_polydata(solution.patches, fields, mesh=meshes[False])
    for name in pd_fresh.point_data:
        assert pd_fresh.point_data[name].tobytes() == pd_shared.point_data[name].tobytes(), name


def test_a_room_mesh_of_the_other_ceiling_choice_is_refused(solution):
    with pytest.raises(ValueError, match="hide_ceiling"):
        room_polydata(solution.patches, room_fields(solution), True, room_mesh(solution.patches, False))


def test_render_solution_draws_every_view_as_a_fresh_mesh_would(solution, tmp_path):
    """render_solution (one mesh per ceiling choice, shared by its views) against each view
    drawn alone with a mesh of its own: the same PNG pixels."""
    written = {p.name for p in render_solution(solution, tmp_path, size_px=SIZE)}
    fields = room_fields(solution)
    taken: set[str] = set()
    compared = 0
    for cam in cameras_for(solution.scene, solution.patches, SIZE):
        stem = f"view-{file_stem(cam.name, taken)}"  # render_solution's own naming
        for style in dict.fromkeys(solution.scene.render.styles):
            name = f"{stem}-{slug(style)}.png"
            assert name in written
            fresh = tmp_path / "fresh" / name
            fresh.parent.mkdir(exist_ok=True)
            render_room(solution.scene, solution.patches, fields, cam, style, fresh).close()
            assert np.array_equal(np.asarray(Image.open(fresh)), np.asarray(Image.open(tmp_path / name)))
            compared += 1
    assert compared >= 2
