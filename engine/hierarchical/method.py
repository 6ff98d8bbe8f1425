"""Hierarchical radiosity end to end: scene → quadtree mesh → links → push–pull → leaves."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ResourceLimitError
from ..patches import PatchSet, build_patches
from ..rays import RayTracer, ray_offset_m
from ..scene import Scene
from .clusters import SEPARATION, HierarchyGather, RootClusters, build_clusters, link_clusters, top_pairs
from .direct import element_direct_lx, sample_direct, scene_sources
from .elements import Forest, forest_from_patches
from .refine import Links, refine_links
from .solve import gather_matrix, pull, push_pull

MESHES = ("uniform", "adaptive")


@dataclass(frozen=True)
class HierarchySettings:
    """Settings of the coarse-to-fine method.

    root_size_m : largest root element side [m] (the coarse PatchSet's patch size)
    mesh : "uniform" (every root subdivided ``uniform_level`` times) | "adaptive"
    uniform_level : subdivisions of every root in a uniform mesh
    max_level : deepest subdivision in an adaptive mesh (by the direct-light oracle)
    link_max_level : deepest subdivision the link oracle may make in an adaptive mesh
        (HSA's minimum element area): deeper, links only use elements that exist
    link_tolerance_lm_m2 : BF oracle, ρ_r F̂_rs B_s above which a link is refined [lm/m²]
    direct_tolerance_lx : direct-light oracle, the spread (max − min) of a leaf's eight E₀
        samples (midpoints and corners) above which an adaptive leaf is subdivided [lx]
    max_rounds : refine–solve rounds
    tolerance : push–pull stopping tolerance [-]
    direct_tolerance, link_tolerance : when set, the two oracles' tolerances as fractions
        of the scene's mean direct illuminance Ē₀ (area-weighted over every root element)
        [-], in place of ``direct_tolerance_lx`` and ``link_tolerance_lm_m2`` (Ē₀ × the
        fraction, in lx and lm/m²): what the pipeline's ``settings.mesh_tolerance`` sets,
        so that one setting means the same in a dim room and a bright one
    max_elements : most leaf elements the mesh may grow to (the patches of an adaptive
        run); beyond, ResourceLimitError (the service's bound on work); None: no bound
    clusters : link far-apart groups of roots once, through coplanar clusters
        (``clusters``); False: the first candidates are every ordered pair of roots
        (exhaustive, O(roots²))
    cluster_separation : a cluster link needs |c_R − c_S| > this × (r_R + r_S) [-]
    """

    root_size_m: float = 1.0
    mesh: str = "adaptive"
    uniform_level: int = 2
    max_level: int = 4
    link_max_level: int = 1
    link_tolerance_lm_m2: float = 1.0
    direct_tolerance_lx: float = 20.0
    max_rounds: int = 3
    tolerance: float = 1e-6
    direct_tolerance: float | None = None
    link_tolerance: float | None = None
    max_elements: int | None = None
    clusters: bool = True
    cluster_separation: float = SEPARATION

    def __post_init__(self):
        if self.mesh not in MESHES:
            raise ValueError(f"mesh must be one of {MESHES}, got {self.mesh!r}")
        if self.root_size_m <= 0:
            raise ValueError(f"root_size_m must be > 0, got {self.root_size_m!r}")


@dataclass(frozen=True)
class HierarchicalSolution:
    """Results on the leaf elements (m leaves) of the final mesh.

    forest : all elements (leaves and their ancestors)
    leaves : (m,) element indices
    direct_lx, indirect_lx, irradiance_lx : (m,) E₀, indirect and total illuminance [lx]
    exitance_lm_m2 : (m,) B [lm/m²]
    links : accepted links; sweeps : push–pull sweeps of the last solve; rounds
    patches : the coarse PatchSet the roots come from; timings_s : per step [s]
    """

    forest: Forest
    leaves: np.ndarray
    direct_lx: np.ndarray
    indirect_lx: np.ndarray
    irradiance_lx: np.ndarray
    exitance_lm_m2: np.ndarray
    links: Links
    sweeps: int
    rounds: int
    patches: PatchSet
    timings_s: dict = field(default_factory=dict)
    oracle: dict = field(default_factory=dict)
    """The tolerances used: ``direct_tolerance_lx`` [lx], ``link_tolerance_lm_m2`` [lm/m²]
    and the mean direct illuminance ``mean_direct_lx`` Ē₀ [lx] they may be relative to."""
    clusters: RootClusters | None = None
    """The root clusters (``clusters``), None when linked exhaustively."""
    cluster_links: Links | None = None
    """Accepted links between cluster nodes (node space of ``clusters``)."""

    def gather(self) -> HierarchyGather:
        """The gather operator G (``G @ B``: irradiance collected by every element [lx])
        of the accepted element and cluster links."""
        return solution_gather(self.forest, self.links, self.clusters, self.cluster_links)

    @property
    def n_elements(self) -> int:
        """Leaf elements: the mesh the results live on."""
        return len(self.leaves)

    @property
    def leaf_area_m2(self) -> np.ndarray:
        return self.forest.area_m2[self.leaves]

    def leaf_polygons_m(self) -> np.ndarray:
        """(m, 4, 3) corners of every leaf, front-facing (right-hand rule) [m]."""
        return self.forest.polygons_m(self.leaves)


def patch_reflectance(scene: Scene, patches: PatchSet) -> np.ndarray:
    """(n,) reflectance of each patch's material [-]."""
    rho = np.array([scene.materials[e.material].reflectance for e in patches.elements])
    return rho[patches.element]


def solution_gather(
    forest: Forest, links: Links, clusters: RootClusters | None, cluster_links: Links | None
) -> HierarchyGather:
    """``HierarchyGather`` of element links and (with clusters) cluster links."""
    g = gather_matrix(forest.n, links.receiver, links.source, links.form_factor)
    if clusters is None or cluster_links is None:
        return HierarchyGather(g)
    c = cluster_links
    return HierarchyGather(g, clusters, gather_matrix(clusters.n_nodes, c.receiver, c.source, c.form_factor))


def root_groups(patches: PatchSet) -> np.ndarray:
    """(n,) a label per patch: one per surface side and normal (a plane, one ρ)."""
    key = np.column_stack([patches.element, patches.side, np.round(patches.normal, 6)])
    return np.unique(key, axis=0, return_inverse=True)[1].ravel()


def refine_by_direct_light(forest: Forest, tolerance_lx: float, max_level: int, sample) -> None:
    """Subdivide leaves, down to ``max_level``, while the spread (max − min) of their eight
    E₀ samples (midpoints and corners) exceeds ``tolerance_lx`` [lx]; ``sample()`` fills
    the samples of new elements."""
    while True:
        leaves = forest.leaves
        leaves = leaves[forest.level[leaves] < max_level]
        samples = np.concatenate([forest.direct_samples_lx[leaves], forest.corner_samples_lx[leaves]], axis=1)
        split = leaves[samples.max(axis=1) - samples.min(axis=1) > tolerance_lx]
        if len(split) == 0:
            return
        forest.subdivide(split)
        sample()


def hierarchical_radiosity(
    scene: Scene, settings: HierarchySettings | None = None, direct_at_points=None
) -> HierarchicalSolution:
    """Direct light from the scene's luminaires, then hierarchical radiosity (see ``refine``).

    ``direct_at_points``: None, or a callable (points_m (m, 3), normals (m, 3)) -> E₀ (m,)
    [lx] that gives the direct light in place of the luminaires' (daylight:
    engine.hierarchical.daylight). Apertures are surfaces with their material's
    reflectance; what glazing transmits leaves the room.
    """
    st = settings or HierarchySettings()
    t = {}
    t0 = time.perf_counter()
    patches = build_patches(scene, st.root_size_m)
    forest = forest_from_patches(patches, patch_reflectance(scene, patches))
    tracer = RayTracer(patches.vertices_m, patches.triangles)
    offset = ray_offset_m(patches.diagonal_m)
    sources = scene_sources(scene)

    def sample():
        leaves = len(forest.leaves) if st.max_elements is not None else 0
        if st.max_elements is not None and leaves > st.max_elements:
            raise ResourceLimitError(
                f"the adaptive mesh grew to {leaves} leaf elements, more than the limit {st.max_elements}; "
                "raise settings.mesh_tolerance or lower settings.mesh_levels",
                limit="patches",
                requested=leaves,
                allowed=st.max_elements,
                field="settings.mesh_tolerance",
            )
        sample_direct(forest, sources, tracer, offset, direct_at_points)

    sample()
    mean_direct_lx = float(forest.area_m2 @ element_direct_lx(forest) / forest.area_m2.sum())
    direct_tol = (
        st.direct_tolerance_lx if st.direct_tolerance is None else st.direct_tolerance * mean_direct_lx
    )
    link_tol = st.link_tolerance_lm_m2 if st.link_tolerance is None else st.link_tolerance * mean_direct_lx
    if st.mesh == "uniform":
        for _ in range(st.uniform_level):
            forest.subdivide(forest.leaves)
        sample()

        def can_split(ids):
            return forest.first_child[ids] >= 0

    else:
        refine_by_direct_light(forest, direct_tol, st.max_level, sample)

        def can_split(ids):
            return (forest.first_child[ids] >= 0) | (forest.level[ids] < st.link_max_level)

    t["mesh"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    e0 = element_direct_lx(forest)
    b = pull(forest, forest.reflectance * e0)
    n_roots = int((forest.level == 0).sum())  # roots are elements 0 … n−1
    clusters, cluster_links = None, None
    if st.clusters:
        clusters = build_clusters(forest, root_groups(patches), patches.element[:n_roots], n_roots)
        stage = link_clusters(
            clusters, forest, *top_pairs(clusters), clusters.node_values(b[:n_roots]), link_tol, tracer, offset,
            st.cluster_separation,
        )  # fmt: skip
        cluster_links, cand_r, cand_s = stage.links, stage.root_receiver, stage.root_source
    else:
        rr, ss = np.meshgrid(np.arange(n_roots), np.arange(n_roots), indexing="ij")
        off = rr != ss
        cand_r, cand_s = rr[off], ss[off]
    links, b = refine_links(forest, cand_r, cand_s, b, can_split, link_tol, tracer, offset, sample, clusters)
    t["links"] = time.perf_counter() - t0
    t["solve"] = 0.0
    rounds = 0
    while True:
        t0 = time.perf_counter()
        e0 = element_direct_lx(forest)
        sol = push_pull(forest, solution_gather(forest, links, clusters, cluster_links), e0, st.tolerance)
        b = sol.exitance_lm_m2
        t["solve"] += time.perf_counter() - t0
        rounds += 1
        if rounds >= st.max_rounds:
            break
        t0 = time.perf_counter()
        r, s = links.receiver, links.source
        again = (forest.reflectance[r] * links.unoccluded * b[s] > link_tol) & (can_split(r) | can_split(s))
        cand_r, cand_s = r[again], s[again]
        if clusters is not None:
            node_b = clusters.node_values(b[:n_roots])
            c = cluster_links
            again_c = clusters.reflectance[c.receiver] * c.unoccluded * node_b[c.source] > link_tol
            if again_c.any():
                stage = link_clusters(
                    clusters, forest, c.receiver[again_c], c.source[again_c], node_b, link_tol, tracer, offset,
                    st.cluster_separation,
                )  # fmt: skip
                cluster_links = Links.concat([c.select(~again_c), stage.links])
                cand_r = np.concatenate([cand_r, stage.root_receiver])
                cand_s = np.concatenate([cand_s, stage.root_source])
        if len(cand_r) == 0:
            t["links"] += time.perf_counter() - t0
            break
        new, b = refine_links(
            forest, cand_r, cand_s, b, can_split, link_tol, tracer, offset, sample, clusters
        )
        links = Links.concat([links.select(~again), new])
        t["links"] += time.perf_counter() - t0
    leaves = forest.leaves
    e0 = element_direct_lx(forest)
    return HierarchicalSolution(
        forest=forest,
        leaves=leaves,
        direct_lx=e0[leaves],
        indirect_lx=sol.indirect_lx[leaves],
        irradiance_lx=e0[leaves] + sol.indirect_lx[leaves],
        exitance_lm_m2=b[leaves],
        links=links,
        sweeps=sol.sweeps,
        rounds=rounds,
        patches=patches,
        timings_s=t,
        oracle={
            "direct_tolerance_lx": direct_tol,
            "link_tolerance_lm_m2": link_tol,
            "mean_direct_lx": mean_direct_lx,
        },
        clusters=clusters,
        cluster_links=cluster_links,
    )


def leaf_irradiance_at_lx(
    solution: HierarchicalSolution, points_m: np.ndarray, normals: np.ndarray
) -> np.ndarray:
    """(k,) illuminance [lx] of the leaf element each sensor point lies on (the mesh's
    piecewise-constant answer), for points (k, 3) [m] on surfaces, facing ``normals`` (k, 3).
    """
    return solution.irradiance_lx[leaf_at_points(solution, points_m, normals)]


def parameters(forest: Forest, ids: np.ndarray, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, t) of points (k, 3) [m] in the parameters of elements ``ids`` (k,) (or (k, m)
    broadcast: ids (m,) against points (k, 1, 3))."""
    d = points_m - forest.origin_m[ids]
    u, v = forest.edge_u_m[ids], forest.edge_v_m[ids]
    uu, uv, vv = (u * u).sum(-1), (u * v).sum(-1), (v * v).sum(-1)
    du, dv = (d * u).sum(-1), (d * v).sum(-1)
    det = uu * vv - uv * uv
    return (du * vv - dv * uv) / det, (dv * uu - du * uv) / det


def leaf_at_points(solution: HierarchicalSolution, points_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(k,) position in ``solution.leaves`` of the leaf each point (k, 3) [m] lies on, on
    the side its normal (k, 3) faces: its root by a plane-and-bounds test, then down the
    quadtree by the quarter it falls in.

    Raises ValueError for a point on no leaf (off every surface, or facing no side).
    """
    f = solution.forest
    p = np.asarray(points_m, dtype=float)
    nq = np.asarray(normals, dtype=float)
    roots = np.flatnonzero(f.level == 0)
    dist = np.abs(np.einsum("kmi,mi->km", p[:, None, :] - f.origin_m[roots][None], f.normal[roots]))
    plane = dist < 1e-6 * solution.patches.diagonal_m + 1e-9
    s, t = parameters(f, roots[None, :], p[:, None, :])
    eps = 1e-9
    inside = (
        plane & (nq @ f.normal[roots].T > 0.5) & (s >= -eps) & (s < 1 + eps) & (t >= -eps) & (t < 1 + eps)
    )
    found = inside.any(axis=1)
    if not found.all():
        raise ValueError(f"sensor point {p[np.flatnonzero(~found)[0]].tolist()} lies on no leaf element")
    e = roots[np.argmax(inside, axis=1)]
    while True:
        inner = f.first_child[e] >= 0
        if not inner.any():
            break
        s, t = parameters(f, e[inner], p[inner])
        e[inner] = f.first_child[e[inner]] + (s >= 0.5) + 2 * (t >= 0.5)
    return np.searchsorted(solution.leaves, e)
