"""Form-factor estimates for links between quadtree elements.

A link (r, s) carries light from source element s to receiver element r: the irradiance it
delivers is E_r = F_rs B_s [lx] for an exitance B_s [lm/m²], with F_rs the form factor from
r to s (by reciprocity, A_s F_sr / A_r). It is estimated as

    F_rs ≈ V_rs · ¼ Σ_q F(dA_q → s)

with F(dA_q → s) the exact point-to-polygon form factor (Lambert's contour integral,
``engine.contour``) from r's four midpoint points q, and V_rs the fraction of four shadow
rays (from those points to s's midpoint points, paired by a fixed derangement) that arrive.
The unoccluded sum is also the upper bound the refinement oracle uses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..contour import contour_form_factor
from ..kernels import element_link_form_factors
from ..rays import RayTracer
from .elements import MIDPOINTS, Forest

if TYPE_CHECKING:
    from .clusters import RootClusters

BLOCK_LINKS = 50_000
PAIRING = np.array([3, 2, 1, 0])
"""Source midpoint paired with each receiver midpoint for the shadow rays (no two rays of
a link parallel for parallel elements)."""


def facing(forest: Forest, r: np.ndarray, s: np.ndarray, tol_m: float) -> np.ndarray:
    """(k,) whether elements r and s can see each other at all: some corner of each lies
    strictly (more than ``tol_m``) in front of the other's plane."""
    pr, ps = forest.polygons_m(r), forest.polygons_m(s)
    s_in_front = (
        np.einsum("kqi,ki->kq", ps - forest.origin_m[r, None, :], forest.normal[r]).max(axis=1) > tol_m
    )
    r_in_front = (
        np.einsum("kqi,ki->kq", pr - forest.origin_m[s, None, :], forest.normal[s]).max(axis=1) > tol_m
    )
    return s_in_front & r_in_front


def unoccluded_form_factors(forest: Forest, r: np.ndarray, s: np.ndarray, offset_m: float) -> np.ndarray:
    """(k,) ¼ Σ_q F(dA_q → s) over receiver r's midpoints, no occlusion [-]."""
    out = np.empty(len(r))
    for a in range(0, len(r), BLOCK_LINKS):
        rr, ss = r[a : a + BLOCK_LINKS], s[a : a + BLOCK_LINKS]
        nrm = forest.normal[rr]
        pts = forest.points_m(rr, MIDPOINTS) + offset_m * nrm[:, None, :]
        ff = contour_form_factor(pts, nrm[:, None, :], forest.polygons_m(ss)[:, None, :, :])
        out[a : a + BLOCK_LINKS] = ff.mean(axis=1)
    return out


def candidate_form_factors(
    forest: Forest, r: np.ndarray, s: np.ndarray, offset_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """((k,) ``facing``, (k,) ``unoccluded_form_factors`` where facing, else 0 [-], (k,)
    whether each lies wholly in front of the other's plane) of candidate links (r, s)
    (k,), by the compiled kernel ``engine.kernels.element_link_form_factors`` (one pass
    per pair; the numpy functions above are its reference,
    tests/engine/hierarchical/test_link_kernels.py)."""
    return element_link_form_factors(
        np.ascontiguousarray(r, np.int64), np.ascontiguousarray(s, np.int64), forest.origin_m, forest.edge_u_m,
        forest.edge_v_m, forest.normal, float(offset_m), float(offset_m),
    )  # fmt: skip


def visibility(
    forest: Forest,
    r: np.ndarray,
    s: np.ndarray,
    tracer: RayTracer,
    offset_m: float,
    clear: np.ndarray | None = None,
) -> np.ndarray:
    """(k,) fraction of the four shadow rays from r's midpoints to s's that arrive; links
    marked ``clear`` (k,) bool (nothing can stand between them: ``shafts_clear``) get 1
    without rays."""
    out = np.ones(len(r))
    todo = np.arange(len(r)) if clear is None else np.flatnonzero(~clear)
    if len(todo) == 0:
        return out
    r, s = r[todo], s[todo]
    origins = forest.points_m(r, MIDPOINTS) + offset_m * forest.normal[r, None, :]
    targets = forest.points_m(s, MIDPOINTS[PAIRING]) + offset_m * forest.normal[s, None, :]
    blocked = tracer.occluded(origins.reshape(-1, 3), targets.reshape(-1, 3)).reshape(len(r), 4)
    out[todo] = 1.0 - blocked.mean(axis=1)
    return out


def element_boxes(forest: Forest, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo (k, 3), hi (k, 3)) bounding boxes of elements ``ids`` (k,) [m]."""
    poly = forest.polygons_m(ids)
    return poly.min(axis=1), poly.max(axis=1)


def shafts_clear(
    forest: Forest, occluders: RootClusters, r: np.ndarray, s: np.ndarray, wholly: np.ndarray, offset_m: float
) -> np.ndarray:
    """(k,) whether no shadow ray of link (r, s) (k,) can be blocked: the two lie wholly
    in front of each other's planes (``wholly`` (k,), so no segment between them crosses
    either's own surface) and no other surface's box meets the shaft between their boxes
    (``clusters.shaft_clear`` on the occluder boxes of ``occluders``, a RootClusters)."""
    from .clusters import shaft_clear_fast

    out = np.zeros(len(r), bool)
    idx = np.flatnonzero(wholly)
    if len(idx) == 0:
        return out
    a, b = r[idx], s[idx]
    lo_a, hi_a = element_boxes(forest, a)
    lo_b, hi_b = element_boxes(forest, b)
    surface = occluders.surface
    own_a, own_b = surface[forest.root_patch[a]], surface[forest.root_patch[b]]
    out[idx] = shaft_clear_fast(occluders, lo_a, hi_a, lo_b, hi_b, own_a, own_b, offset_m)
    return out
