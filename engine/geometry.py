"""Planar polygons in 3-D: normals, areas, planes and 2-D frames.

Every function is pure and vectorised where it matters. Polygons are ``(k, 3)`` arrays of
vertices [m]; the front side follows the right-hand rule over the vertex order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely


def newell_vector(vertices_m: np.ndarray) -> np.ndarray:
    """Newell's vector of a polygon: direction = normal, length = 2 × area.

    vertices_m : (k, 3) float [m]
    returns    : (3,) float [m²]
    """
    v = np.asarray(vertices_m, dtype=float)
    w = np.roll(v, -1, axis=0)
    return np.cross(v, w).sum(axis=0)


def polygon_area_m2(vertices_m: np.ndarray) -> float:
    """Area of a planar polygon [m²]."""
    return 0.5 * float(np.linalg.norm(newell_vector(vertices_m)))


def polygon_normal(vertices_m: np.ndarray) -> np.ndarray:
    """Unit front normal (right-hand rule) of a planar polygon; zero vector if degenerate."""
    n = newell_vector(vertices_m)
    length = np.linalg.norm(n)
    return n / length if length > 0 else n


def planarity_deviation_m(vertices_m: np.ndarray) -> float:
    """Largest distance of a vertex from the polygon's Newell plane [m]."""
    v = np.asarray(vertices_m, dtype=float)
    n = polygon_normal(v)
    d = (v - v.mean(axis=0)) @ n
    return float(np.abs(d).max())


@dataclass(frozen=True)
class PlaneFrame:
    """An orthonormal frame on a plane: ``p = origin + x·u + y·v``, normal = u × v.

    ``u`` runs along the polygon's first edge, so a floor drawn from (0, 0) along +x gets
    a grid aligned with the room.
    """

    origin_m: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray

    def to_2d(self, points_m: np.ndarray) -> np.ndarray:
        """(k, 3) [m] -> (k, 2) plane coordinates [m]."""
        d = np.asarray(points_m, dtype=float) - self.origin_m
        return np.stack([d @ self.u, d @ self.v], axis=-1)

    def to_3d(self, points_2d_m: np.ndarray) -> np.ndarray:
        """(k, 2) plane coordinates [m] -> (k, 3) [m]."""
        p = np.asarray(points_2d_m, dtype=float)
        return self.origin_m + p[..., :1] * self.u + p[..., 1:2] * self.v

    def distance_m(self, points_m: np.ndarray) -> np.ndarray:
        """Signed distance of points from the plane along the normal [m]."""
        return (np.asarray(points_m, dtype=float) - self.origin_m) @ self.normal


def plane_frame(vertices_m: np.ndarray) -> PlaneFrame:
    """The frame of a polygon's plane, origin at its first vertex."""
    v = np.asarray(vertices_m, dtype=float)
    n = polygon_normal(v)
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.linalg.norm(edges - np.outer(edges @ n, n), axis=1)
    e = edges[int(np.argmax(lengths > 1e-12 * max(lengths.max(), 1e-300)))]
    u = e - (e @ n) * n
    u = u / np.linalg.norm(u)
    return PlaneFrame(origin_m=v[0].copy(), u=u, v=np.cross(n, u), normal=n)


def polygon_2d(frame: PlaneFrame, outer_m: np.ndarray, cutouts_m=()) -> shapely.Polygon:
    """A shapely polygon in plane coordinates, with cut-outs (apertures, holes) removed."""
    outer = shapely.Polygon(frame.to_2d(outer_m))
    if not cutouts_m:
        return shapely.make_valid(outer) if not outer.is_valid else outer
    cut = shapely.union_all([shapely.Polygon(frame.to_2d(c)) for c in cutouts_m])
    return outer.difference(cut)


def rotation_about_axis(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """(3, 3) rotation matrix, counter-clockwise about ``axis`` seen from its tip (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * k + (1 - np.cos(angle_rad)) * (k @ k)


def orthonormal_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two tangents (t1, t2) with (t1, t2, n) right-handed, for (m, 3) unit normals.

    Branch-free construction of Duff et al. (2017), "Building an orthonormal basis,
    revisited", JCGT 6(1).
    """
    n = np.asarray(normals, dtype=float)
    sign = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t1 = np.stack([1 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    t2 = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t1, t2
