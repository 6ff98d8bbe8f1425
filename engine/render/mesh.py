"""Patch values -> a renderable triangle mesh with per-vertex (Gouraud) and per-cell values.

A PatchSet keeps separate vertices for every patch piece, so neighbouring patches do not
share vertices. For smooth shading the vertices of one element *side* (a surface, or an
aperture, seen from one face) are welded where they coincide, and each welded vertex gets
the area-weighted mean of the values of the patches that touch it:

    v_w = Σ_p A_p x_p / Σ_p A_p     over the distinct patches p with a triangle at w

Welding never crosses an element or a side, so values do not bleed around a room corner,
from a wall into its window, or from one face of a two-sided partition to the other.

One-sided elements contribute their triangles as wound in the PatchSet (front = right-hand
rule). Two-sided elements contribute them twice: once as wound, carrying the front patch's
values, and once with reversed winding, carrying the back patch's values, so back-face
culling shows each face its own value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv

from ..patches import PatchSet


@dataclass(frozen=True)
class FacetMesh:
    """Triangles of the rendered faces, with welded vertices.

    f faces (triangles), w welded vertices:

    vertices_m : (w, 3) float   welded vertex positions [m]
    faces : (f, 3) int64        indices into ``vertices_m``, wound so the visible side is front
    face_patch : (f,) int64     the patch whose value each face shows
    face_element : (f,) int64   element index of each face
    vertex_element : (w,) int64 element of each welded vertex
    """

    vertices_m: np.ndarray
    faces: np.ndarray
    face_patch: np.ndarray
    face_element: np.ndarray
    vertex_element: np.ndarray


def facet_mesh(patches: PatchSet, exclude_elements: frozenset[int] = frozenset()) -> FacetMesh:
    """The faces to draw: every one-sided triangle once, every two-sided triangle twice.

    exclude_elements : element indices to leave out (e.g. the ceiling in a plan view)
    """
    tri = patches.triangles
    front = patches.triangle_front_patch
    back = patches.triangle_back_patch
    two = back >= 0
    faces = np.concatenate([tri, tri[two][:, ::-1]])
    face_patch = np.concatenate([front, back[two]])
    side = np.concatenate([np.ones(len(tri), np.int64), -np.ones(int(two.sum()), np.int64)])
    face_element = patches.element[face_patch]
    keep = ~np.isin(face_element, np.fromiter(exclude_elements, np.int64, len(exclude_elements)))
    faces, face_patch, side, face_element = (
        faces[keep],
        face_patch[keep],
        side[keep],
        face_element[keep],
    )
    return _weld(patches, faces, face_patch, face_element, side)


def _weld(patches, faces, face_patch, face_element, side) -> FacetMesh:
    """Merge coincident vertices that belong to the same element and side."""
    corner_vertex = faces.ravel()
    corner_element = np.repeat(face_element, 3)
    corner_side = np.repeat(side, 3)
    quantum_m = 1e-7 * max(patches.diagonal_m, 1e-9)
    q = np.round(patches.vertices_m[corner_vertex] / quantum_m).astype(np.int64)
    key = np.column_stack([corner_element, corner_side, q])
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    return FacetMesh(
        vertices_m=patches.vertices_m[corner_vertex[first]],
        faces=inverse.reshape(-1, 3).astype(np.int64),
        face_patch=face_patch.astype(np.int64),
        face_element=face_element.astype(np.int64),
        vertex_element=corner_element[first].astype(np.int64),
    )


def vertex_patch_pairs(mesh: FacetMesh) -> np.ndarray:
    """(k, 2) int64 the distinct (welded vertex, patch) pairs of the mesh's faces, sorted by
    vertex then patch: each patch counted once per vertex in ``vertex_values``. They
    depend on the mesh alone, so every array drawn on one mesh shares them."""
    corners = mesh.faces.ravel().astype(np.int64)
    patch = np.repeat(mesh.face_patch, 3).astype(np.int64)
    span = int(patch.max()) + 1 if len(patch) else 1
    code = np.unique(corners * span + patch)  # one sort of int64 codes, not of rows
    return np.column_stack([code // span, code % span])


def vertex_values(
    mesh: FacetMesh,
    patch_area_m2: np.ndarray,
    patch_values: np.ndarray,
    pairs: np.ndarray | None = None,
) -> np.ndarray:
    """Area-weighted mean of the values of the distinct patches around each welded vertex.

    patch_area_m2 : (n,) float [m²]
    patch_values : (n,) float, any unit
    pairs : (k, 2) int64 ``vertex_patch_pairs(mesh)``, when the caller has them already
    returns : (w,) float, same unit
    """
    w = len(mesh.vertices_m)
    pairs = vertex_patch_pairs(mesh) if pairs is None else pairs
    area = patch_area_m2[pairs[:, 1]]
    num = np.bincount(pairs[:, 0], weights=area * patch_values[pairs[:, 1]], minlength=w)
    den = np.bincount(pairs[:, 0], weights=area, minlength=w)
    return num / np.where(den > 0, den, 1.0)


def polydata(
    mesh: FacetMesh,
    patch_area_m2: np.ndarray,
    arrays: dict[str, np.ndarray],
    pairs: np.ndarray | None = None,
) -> pv.PolyData:
    """A pyvista PolyData with each array per cell (the patch value) and per point (Gouraud).

    arrays : name -> (n,) per-patch values; both ``point_data[name]`` and ``cell_data[name]``
    are set. ``cell_data['patch']`` and ``cell_data['element']`` name each face's origin.
    pairs : (k, 2) int64 ``vertex_patch_pairs(mesh)`` when known (else formed once here,
    for every array).
    """
    pairs = vertex_patch_pairs(mesh) if pairs is None else pairs
    cells = np.column_stack([np.full(len(mesh.faces), 3, np.int64), mesh.faces]).ravel()
    pd = pv.PolyData(mesh.vertices_m.astype(float), cells)
    for name, values in arrays.items():
        values = np.asarray(values, dtype=float)
        pd.point_data[name] = vertex_values(mesh, patch_area_m2, values, pairs)
        pd.cell_data[name] = values[mesh.face_patch]
    pd.cell_data["patch"] = mesh.face_patch
    pd.cell_data["element"] = mesh.face_element
    return pd
