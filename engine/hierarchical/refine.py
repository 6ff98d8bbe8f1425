"""Coarse-to-fine form factors: Hanrahan–Salzman–Aupperle (1991) hierarchical radiosity
with BF refinement, plus a direct-light oracle for the mesh.

Two oracles decide where the work goes:

- **links (BF)**: a link (r, s) is accepted when the exitance it can add to r,
  ρ_r · F̂_rs · B_s [lm/m²] with F̂_rs the *unoccluded* estimate (an upper bound of the
  occluded one), is at most ``link_tolerance_lm_m2``; otherwise the larger of the two
  elements is subdivided (the other if the larger may not be) and the link replaced by
  four links to its children. Links whose estimate is 0 although the elements face each
  other (one straddles the other's plane) are refined the same way. Accepted links get
  their shadow-ray visibility (``links.visibility``).
- **direct light (adaptive mesh only)**: a leaf is subdivided while the spread of its
  eight E₀ samples (four midpoints, four corners), max − min [lx], exceeds
  ``direct_tolerance_lx``: this is what puts small elements along shadow edges and near
  luminaires, which are not elements themselves (so no link of theirs could be refined). It is stated in illuminance, the
  quantity sensors report, rather than in exitance (which would give dark floors, whose
  illuminance is what a workplane grid reads, a coarser mesh).

In a ``uniform`` mesh every root is subdivided ``uniform_level`` times first and links
may refine down to those leaves only. In an ``adaptive`` mesh the direct-light oracle
subdivides down to ``max_level``; the link oracle may use every element that exists and
create new ones down to ``link_max_level`` (HSA's minimum element area). Refinement runs
again after each solve with the new B (links are only ever refined), until no link
changes or ``max_rounds``.

The link oracle is stated in exitance, as HSA's BF: it bounds the radiosity error. The
indirect illuminance a sensor reads on a dark surface (ρ = 0.2) is therefore resolved
less finely than on a light one; docs/methods.md gives the figures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..rays import RayTracer
from .elements import Forest
from .links import candidate_form_factors, shafts_clear, visibility

if TYPE_CHECKING:
    from .clusters import RootClusters


@dataclass(frozen=True)
class Links:
    """Accepted links: receiver (k,), source (k,), form factor F_rs (k,) with visibility,
    unoccluded estimate (k,) [-]."""

    receiver: np.ndarray
    source: np.ndarray
    form_factor: np.ndarray
    unoccluded: np.ndarray

    def __len__(self) -> int:
        return len(self.receiver)

    def select(self, mask: np.ndarray) -> Links:
        return Links(self.receiver[mask], self.source[mask], self.form_factor[mask], self.unoccluded[mask])

    @staticmethod
    def concat(parts: list[Links]) -> Links:
        return Links(*(np.concatenate([getattr(p, f) for p in parts]) for f in Links.__dataclass_fields__))


def refine_links(
    forest: Forest,
    receiver: np.ndarray,
    source: np.ndarray,
    exitance_lm_m2: np.ndarray,
    can_split: Callable[[np.ndarray], np.ndarray],
    tolerance_lm_m2: float,
    tracer: RayTracer,
    offset_m: float,
    on_new_elements: Callable[[], None],
    occluders: RootClusters | None = None,
) -> tuple[Links, np.ndarray]:
    """Refine candidate links until every one is accepted (see module doc). With
    ``occluders`` (the ``clusters.RootClusters`` of the roots) an accepted link whose
    shaft is clear (``links.shafts_clear``) casts no shadow rays: its visibility is 1,
    as its rays would find.

    returns (accepted links, exitance extended to elements created on the way)
    """
    b = exitance_lm_m2
    accepted = [Links(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0))]
    r, s = np.asarray(receiver, np.int64), np.asarray(source, np.int64)
    while len(r):
        ok, f0, wholly = candidate_form_factors(forest, r, s, offset_m)
        r, s, f0, wholly = r[ok], s[ok], f0[ok], wholly[ok]
        want = (forest.reflectance[r] * f0 * b[s] > tolerance_lm_m2) | (f0 <= 0)
        r_ok, s_ok = can_split(r), can_split(s)
        larger_r = forest.area_m2[r] >= forest.area_m2[s]
        split_r = want & r_ok & (larger_r | ~s_ok)
        split_s = want & ~split_r & s_ok
        keep = ~(split_r | split_s) & (f0 > 0)
        kr, ks = r[keep], s[keep]
        clear = None if occluders is None else shafts_clear(forest, occluders, kr, ks, wholly[keep], offset_m)
        f = f0[keep] * visibility(forest, kr, ks, tracer, offset_m, clear)
        seen = f > 0
        accepted.append(Links(kr[seen], ks[seen], f[seen], f0[keep][seen]))
        before = forest.n
        forest.subdivide(np.concatenate([r[split_r], s[split_s]]))
        if forest.n > before:
            b = np.concatenate([b, b[forest.parent[before:]]])  # parents precede children
            on_new_elements()
        rr = forest.children(r[split_r]).ravel()
        ss = forest.children(s[split_s]).ravel()
        r = np.concatenate([rr, np.repeat(r[split_s], 4)])
        s = np.concatenate([np.repeat(s[split_r], 4), ss])
    return Links.concat(accepted), b
