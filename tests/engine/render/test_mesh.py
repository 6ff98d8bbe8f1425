"""Vertex interpolation and the rendered face set (engine.render.mesh)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.patches import build_patches
from engine.render.cameras import ceiling_elements
from engine.render.mesh import FacetMesh, facet_mesh, polydata, vertex_values
from engine.scene import Scene

from .synthetic import box_scene


def square_scene() -> Scene:
    return Scene.model_validate(
        {
            "materials": {"m": {"reflectance": 0.5}},
            "surfaces": [
                {
                    "name": "sq",
                    "material": "m",
                    "vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
                }
            ],
        }
    )


def test_weighted_mean_of_two_patches_closed_form():
    # two triangles share vertex 1; patch areas 1 and 3 m², values 0 and 4:
    # v1 = (1·0 + 3·4) / (1 + 3) = 3; the unshared vertices keep their patch's value
    mesh = FacetMesh(
        vertices_m=np.zeros((4, 3)),
        faces=np.array([[0, 1, 2], [1, 3, 2]]),
        face_patch=np.array([0, 1]),
        face_element=np.array([0, 0]),
        vertex_element=np.zeros(4, np.int64),
    )
    v = vertex_values(mesh, np.array([1.0, 3.0]), np.array([0.0, 4.0]))
    assert_allclose(v, [0.0, 3.0, 3.0, 4.0], rtol=1e-12)


def test_linear_field_on_a_2x2_patch_square():
    # four 0.5 m patches with value f(centroid) = x + 10 y: equal areas, so a vertex gets
    # f at the mean of its patches' centroids — f(0.5, 0.5) = 5.5 in the middle,
    # f(0.25, 0.25) = 2.75 at the corner (0, 0), f(0.5, 0.25) = 3 at the edge point (0.5, 0).
    patches = build_patches(square_scene(), 0.5)
    assert patches.n_patches == 4
    values = patches.centroid_m[:, 0] + 10 * patches.centroid_m[:, 1]
    mesh = facet_mesh(patches)
    v = vertex_values(mesh, patches.area_m2, values)
    assert len(mesh.vertices_m) == 9  # welded 3 × 3 lattice
    for point, want in (((0.5, 0.5), 5.5), ((0, 0), 2.75), ((0.5, 0), 3.0), ((1, 1), 8.25)):
        k = np.flatnonzero(np.all(np.isclose(mesh.vertices_m[:, :2], point), axis=1))
        assert len(k) == 1
        assert_allclose(v[k[0]], want, rtol=1e-12)


def test_no_bleeding_across_elements():
    # each element gets its own constant: every vertex must carry exactly its element's
    # value, also at room corners and window edges where elements meet
    patches = build_patches(box_scene(), 0.5)
    values = 10.0 * patches.element.astype(float) + 1.0
    mesh = facet_mesh(patches)
    v = vertex_values(mesh, patches.area_m2, values)
    assert_allclose(v, 10.0 * mesh.vertex_element + 1.0, rtol=1e-12)


def test_two_sided_elements_get_reversed_back_faces():
    patches = build_patches(box_scene(), 0.5)
    mesh = facet_mesh(patches)
    n_two = int((patches.triangle_back_patch >= 0).sum())
    assert n_two > 0
    assert len(mesh.faces) == len(patches.triangles) + n_two
    p = mesh.vertices_m[mesh.faces]
    normals = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # every face's winding gives the normal of the patch it shows
    assert_allclose(normals, patches.normal[mesh.face_patch], atol=1e-9)


def test_exclude_ceiling_and_polydata_arrays():
    patches = build_patches(box_scene(), 0.5)
    ceiling = ceiling_elements(patches)
    assert [patches.elements[e].name for e in ceiling] == ["ceiling"]
    mesh = facet_mesh(patches, ceiling)
    assert not np.isin(mesh.face_element, list(ceiling)).any()
    values = np.arange(patches.n_patches, dtype=float)
    pd = polydata(mesh, patches.area_m2, {"x": values})
    assert pd.n_cells == len(mesh.faces)
    assert_allclose(pd.cell_data["x"], values[mesh.face_patch])
    assert pd.point_data["x"].shape == (pd.n_points,)


@pytest.mark.parametrize("size_m", [0.3, 0.5])
def test_vertex_values_stay_within_patch_range(size_m):
    # a weighted mean is a convex combination: never outside the patch values' range
    patches = build_patches(box_scene(), size_m)
    rng = np.random.default_rng(3)
    values = rng.uniform(5, 50, patches.n_patches)
    v = vertex_values(facet_mesh(patches), patches.area_m2, values)
    assert v.min() >= values.min() - 1e-12 and v.max() <= values.max() + 1e-12
