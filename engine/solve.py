"""Solve the radiosity system  B = M + ρ (E₀ + K B)  for the exitance B [lm/m²].

Written as A B = b with A = I − diag(ρ) K and b = M + ρ E₀. ``(I − ρK)⁻¹`` is never
formed; every solver stops on the relative residual ‖b − A B‖ / ‖b‖ ≤ tolerance.

- ``jacobi``: B ← D⁻¹(b − (A − D) B); one sparse product per sweep (the default).
- ``gauss_seidel``: forward sweeps, (D + L) B ← b − U B, by a sparse triangular solve.
- ``southwell``: progressive refinement: repeatedly shoot the patch with the most
  unshot flux A_j r_j (Cohen et al. 1988); the residual is the unshot exitance.
- ``direct``: sparse LU (SuperLU), for small n.
- ``gmres``: restarted GMRES, Jacobi-preconditioned on the right (``gmres_blocks``), the
  default: the fewest products with K.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from .errors import ConvergenceError
from .kernels import transpose_product_rows
from .rays import default_threads

DIRECT_MAX_PATCHES = 20_000
# Fᵀ v is summed over this many row blocks of F (equal shares of its entries), one partial
# sum each, added in block order: the result does not depend on the number of threads.
TRANSPOSE_BLOCKS = 8


@dataclass(frozen=True)
class SolveResult:
    """exitance_lm_m2 (n,) [lm/m²]; iterations; relative residual [-]; solver name;
    irradiance_lx (n,): K B, the reflected irradiance [lx], where the solver has it
    (``gmres``), else None."""

    exitance_lm_m2: np.ndarray
    iterations: int
    residual: float
    solver: str
    irradiance_lx: np.ndarray | None = None


class ArrivalOperator:
    """The arrival operator K (K_ij = A_j F_ji / A_i, irradiance on i per unit exitance of j
    [lx per lm/m²]) applied without forming it: K x = Fᵀ (A ∘ x) / A.

    Forming K (a transpose and two scalings of F) and then A = I − diag(ρ) K held three more
    copies of F's nnz entries; this keeps only F. The product runs on threads (the kernel
    releases the GIL) over ``TRANSPOSE_BLOCKS`` fixed row blocks of F, so it is the same
    bit for bit on any number of threads, and each column of a block of vectors gets the
    same sums as it would alone.

    form_factors : (n, n) CSR F [-];  area_m2 : (n,) patch areas [m²]
    """

    def __init__(self, form_factors: sp.csr_matrix, area_m2: np.ndarray, threads: int | None = None):
        f = form_factors.tocsr()
        if f.shape[0] != f.shape[1]:
            raise ValueError(f"form factors must be square, got {f.shape}")
        self._f = f
        self.area_m2 = np.asarray(area_m2, dtype=float)
        self.shape = f.shape
        self.threads = threads or default_threads()
        cuts = np.searchsorted(f.indptr, np.linspace(0, f.nnz, TRANSPOSE_BLOCKS + 1), side="left")
        cuts = np.minimum(cuts, f.shape[0])
        cuts[0], cuts[-1] = 0, f.shape[0]
        self._blocks = [(int(a), int(b)) for a, b in itertools.pairwise(cuts)]

    def diagonal(self) -> np.ndarray:
        """K_ii = F_ii (n,) [lx per lm/m²]."""
        return self._f.diagonal()

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        """K x for x (n,) or (n, k) exitance [lm/m²] -> irradiance [lx], same shape."""
        x = np.asarray(x, dtype=float)
        v = np.ascontiguousarray((self.area_m2 * x.T).T.reshape(len(x), -1))
        f = self._f
        parts = [np.zeros((self.shape[0], v.shape[1])) for _ in self._blocks]

        def run(b: int) -> None:
            lo, hi = self._blocks[b]
            transpose_product_rows(f.indptr, f.indices, f.data, v, lo, hi, parts[b])

        if self.threads == 1:
            for b in range(len(parts)):
                run(b)
        else:
            with ThreadPoolExecutor(min(self.threads, len(parts))) as pool:
                list(pool.map(run, range(len(parts))))
        out = parts[0]
        for p in parts[1:]:
            out += p
        out /= self.area_m2[:, None]
        return out.reshape(x.shape)


def _column_sweeps(step, b: np.ndarray, d: np.ndarray, tol: float, max_it: int):
    """Jacobi sweeps x ← step(x[:, active], active) on the columns of b (n, k) still
    iterating; a column stops when ‖d ∘ (x_new − x)‖ / ‖b‖ ≤ tol (the residual of x).
    d : (n, k) diagonal of each column's system (broadcast views are fine).
    returns (x (n, k), sweeps per column (k,), ‖b‖ per column (k,))"""
    nb = np.linalg.norm(b, axis=0)
    x = b / d
    its = np.zeros(b.shape[1], dtype=int)
    active = np.flatnonzero(nb > 0)
    x[:, nb == 0] = 0.0
    it = 0
    while active.size and it < max_it:
        xa = x[:, active]
        x_new = step(xa, active)
        it += 1
        res = np.linalg.norm(d[:, active] * (x_new - xa), axis=0) / nb[active]
        x[:, active] = x_new
        its[active] = it
        active = active[res > tol]
    return x, its, nb


def jacobi_blocks(
    arrival, reflectance: np.ndarray, b: np.ndarray, tol: float, max_it: int
) -> list[SolveResult]:
    """Jacobi sweeps on A B = b, A = I − diag(ρ) K, for k right-hand sides b (n, k) at once,
    without forming A: B ← (b + ρ ∘ (K B − K_ii B)) / (1 − ρ K_ii). ``reflectance`` : (n,)
    for every column, or (n, k) one per column (colour bands: ``jacobi_bands``).

    ``arrival`` : K as an ``ArrivalOperator`` or a CSR matrix (anything with ``@`` and
    ``diagonal()``). As in ``jacobi_columns``, a column stops at its own residual
    (‖d ∘ (B_new − B)‖ / ‖b‖ ≤ tol), so each column gets exactly its own solve's answer;
    the final residuals ‖b − A B‖ / ‖b‖ take one more product for all columns.
    """
    rho = np.asarray(reflectance, dtype=float)
    rho = np.broadcast_to(rho[:, None] if rho.ndim == 1 else rho, b.shape)
    kd = np.asarray(arrival.diagonal(), dtype=float)[:, None]
    d = 1.0 - rho * kd

    def step(xa: np.ndarray, active: np.ndarray) -> np.ndarray:
        return (b[:, active] + rho[:, active] * (arrival @ xa - kd * xa)) / d[:, active]

    x, its, nb = _column_sweeps(step, b, d, tol, max_it)
    lit = np.flatnonzero(nb > 0)
    final = np.zeros(b.shape[1])
    if lit.size:
        r = b[:, lit] - x[:, lit] + rho[:, lit] * (arrival @ x[:, lit])
        final[lit] = np.linalg.norm(r, axis=0) / nb[lit]
    out = []
    for k in range(b.shape[1]):
        _stop("jacobi", int(its[k]), float(final[k]), tol, max_it)
        out.append(SolveResult(x[:, k].copy(), int(its[k]), float(final[k]), "jacobi"))
    return out


GMRES_RESTART = 40
"""Krylov vectors per GMRES cycle before a restart (each column keeps 2 × this many (n,)
vectors: the basis and its products)."""


class _Arnoldi:
    """One column's GMRES cycle: the basis V of the Krylov space of A D⁻¹ from the residual
    r₀, the preconditioned vectors Z = D⁻¹ V and their products K Z, the Hessenberg matrix
    reduced by Givens rotations, and g (|g[j]| is the residual norm after j steps)."""

    def __init__(self, r0: np.ndarray, beta: float, restart: int):
        self.v = [r0 / beta]
        self.z: list[np.ndarray] = []
        self.kz: list[np.ndarray] = []
        self.h = np.zeros((restart + 1, restart))
        self.cs = np.zeros(restart)
        self.sn = np.zeros(restart)
        self.g = np.zeros(restart + 1)
        self.g[0] = beta
        self.done = False

    def step(self, z: np.ndarray, kz: np.ndarray, rho: np.ndarray) -> float:
        """Add the product K z of z = D⁻¹ v_j; returns the residual estimate |g[j + 1]|."""
        j = len(self.z)
        self.z.append(z)
        self.kz.append(kz)
        w = z - rho * kz  # A z
        h = self.h
        for i, vi in enumerate(self.v):  # modified Gram–Schmidt
            h[i, j] = _dot(w, vi)
            w -= h[i, j] * vi
        h[j + 1, j] = np.sqrt(_dot(w, w))
        if h[j + 1, j] > 0:
            self.v.append(w / h[j + 1, j])
        else:  # the Krylov space holds the solution
            self.done = True
        for i in range(j):  # earlier rotations on the new column
            a, b = h[i, j], h[i + 1, j]
            h[i, j], h[i + 1, j] = self.cs[i] * a + self.sn[i] * b, -self.sn[i] * a + self.cs[i] * b
        r = float(np.hypot(h[j, j], h[j + 1, j]))
        self.cs[j], self.sn[j] = (h[j, j] / r, h[j + 1, j] / r) if r > 0 else (1.0, 0.0)
        h[j, j], h[j + 1, j] = r, 0.0
        self.g[j + 1] = -self.sn[j] * self.g[j]
        self.g[j] = self.cs[j] * self.g[j]
        return abs(float(self.g[j + 1]))

    def update(self) -> tuple[np.ndarray, np.ndarray]:
        """The cycle's correction to x and to K x: Z y and (K Z) y, y solving the reduced
        least-squares problem (upper-triangular H y = g)."""
        m = len(self.z)
        y = np.zeros(m)
        for i in range(m - 1, -1, -1):
            y[i] = (self.g[i] - self.h[i, i + 1 : m] @ y[i + 1 :]) / self.h[i, i]
        return sum(yi * zi for yi, zi in zip(y, self.z, strict=True)), sum(
            yi * kzi for yi, kzi in zip(y, self.kz, strict=True)
        )


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """a · b for (n,) vectors, without BLAS: on a loaded two-core machine BLAS's own
    threads spin beside the product's and slow both."""
    return float(np.einsum("i,i->", a, b))


def gmres_blocks(
    arrival,
    reflectance: np.ndarray,
    b: np.ndarray,
    tol: float,
    max_it: int,
    restart: int = GMRES_RESTART,
) -> list[SolveResult]:
    """Restarted GMRES (Saad & Schultz 1986) on A B = b, A = I − diag(ρ) K, right-
    preconditioned by the Jacobi diagonal D = I − diag(ρ) diag(K), for k right-hand sides
    b (n, k) [lm/m²] at once: each column has its own Krylov space and stops on its own,
    and every iteration applies K once to all columns still iterating (``arrival``: an
    ``ArrivalOperator`` or a CSR K; ``reflectance`` (n,) or (n, k) [-]).

    Stopping rule (the one every solver here has): a column stops when its relative
    residual ‖b − A B‖ / ‖b‖ ≤ ``tol``, ‖·‖ the 2-norm over patches of exitance [lm/m²].
    GMRES minimises that residual over the Krylov space (right preconditioning leaves the
    residual unpreconditioned). The residual is tested on the true residual: A B = B −
    ρ (K B) with K B kept as the same combination of the products that built B (K is
    linear, so it equals a fresh product up to rounding; no extra product is needed), and a
    cycle whose estimate was met but whose true residual is not restarts. ``iterations``
    counts products with K per column; ``max_it`` bounds them. ``irradiance_lx`` = K B.

    On a spectrum like radiosity's (eigenvalues of A on [1 − ρ_max, 1 + ε]) GMRES needs
    about half the products of Jacobi for the same residual.
    """
    rho = np.asarray(reflectance, dtype=float)
    rho = np.broadcast_to(rho[:, None] if rho.ndim == 1 else rho, b.shape)
    kd = np.asarray(arrival.diagonal(), dtype=float)
    n, k = b.shape
    nb = np.sqrt(np.einsum("ij,ij->j", b, b))
    x = np.zeros((n, k))
    kx = np.zeros((n, k))
    its = np.zeros(k, dtype=int)
    res = np.zeros(k)
    active = [c for c in range(k) if nb[c] > 0]
    while active:
        cycles = {}
        for c in active:
            r = b[:, c] - x[:, c] + rho[:, c] * kx[:, c]
            beta = np.sqrt(_dot(r, r))
            res[c] = beta / nb[c]
            if res[c] > tol and its[c] < max_it:
                cycles[c] = _Arnoldi(r, beta, restart)
        if not cycles:
            break
        live = list(cycles)
        for _ in range(restart):
            live = [c for c in live if its[c] < max_it]
            if not live:
                break
            d = 1.0 - rho[:, live] * kd[:, None]
            z = np.stack([cycles[c].v[-1] for c in live], axis=1) / d
            kz = arrival @ z
            going = []
            for j, c in enumerate(live):
                its[c] += 1
                estimate = cycles[c].step(z[:, j].copy(), kz[:, j].copy(), rho[:, c])
                if estimate > tol * nb[c] and not cycles[c].done:
                    going.append(c)
            live = going
        for c, cyc in cycles.items():
            if cyc.z:
                dx, dkx = cyc.update()
                x[:, c] += dx
                kx[:, c] += dkx
        active = list(cycles)
    for c in range(k):
        if nb[c] > 0:
            r = b[:, c] - x[:, c] + rho[:, c] * kx[:, c]
            res[c] = np.sqrt(_dot(r, r)) / nb[c]
    out = []
    for c in range(k):
        _stop("gmres", int(its[c]), float(res[c]), tol, max_it)
        out.append(SolveResult(x[:, c].copy(), int(its[c]), float(res[c]), "gmres", kx[:, c].copy()))
    return out


def system_matrix(arrival: sp.csr_matrix, reflectance: np.ndarray) -> sp.csr_matrix:
    """A = I − diag(ρ) K."""
    n = arrival.shape[0]
    return (sp.identity(n, format="csr") - sp.diags(reflectance) @ arrival).tocsr()


def relative_residual(a: sp.csr_matrix, b: np.ndarray, x: np.ndarray) -> float:
    nb = np.linalg.norm(b)
    return float(np.linalg.norm(b - a @ x) / nb) if nb > 0 else 0.0


def _stop(solver: str, it: int, res: float, tol: float, max_it: int) -> None:
    if res > tol:
        raise ConvergenceError(
            f"{solver} did not reach relative residual {tol:g} in {max_it} iterations (reached {res:.3g})",
            iterations=it,
            residual=res,
        )


def jacobi(a: sp.csr_matrix, b: np.ndarray, tol: float, max_it: int) -> SolveResult:
    """Jacobi sweeps with one sparse product each: the residual b − A x_k equals
    D (x_{k+1} − x_k), so it comes from the step itself."""
    d = a.diagonal()
    off = (a - sp.diags(d)).tocsr()
    nb = np.linalg.norm(b)
    if nb == 0:
        return SolveResult(np.zeros_like(b), 0, 0.0, "jacobi")
    x = b / d
    it = 0
    res = np.inf
    while it < max_it:
        x_new = (b - off @ x) / d
        it += 1
        res = float(np.linalg.norm(d * (x_new - x)) / nb)  # residual of x
        x = x_new
        if res <= tol:
            break
    res = relative_residual(a, b, x)
    _stop("jacobi", it, res, tol, max_it)
    return SolveResult(x, it, res, "jacobi")


def jacobi_columns(a: sp.csr_matrix, b: np.ndarray, tol: float, max_it: int) -> list[SolveResult]:
    """Jacobi on several right-hand sides at once, b : (n, k): each sweep is one sparse
    product with the columns still iterating, so K is read once for all of them. A column
    stops when its own residual reaches ``tol``: it takes the same steps as ``jacobi`` on
    that column alone (the same answer, not one converged further by its neighbours)."""
    d = a.diagonal()
    off = (a - sp.diags(d)).tocsr()
    dk = np.broadcast_to(d[:, None], b.shape)
    x, its, _ = _column_sweeps(
        lambda xa, active: (b[:, active] - off @ xa) / dk[:, active], b, dk, tol, max_it
    )
    out = []
    for k in range(b.shape[1]):
        res = relative_residual(a, b[:, k], x[:, k])
        _stop("jacobi", int(its[k]), res, tol, max_it)
        out.append(SolveResult(x[:, k].copy(), int(its[k]), res, "jacobi"))
    return out


def jacobi_bands(
    arrival, reflectance: np.ndarray, b: np.ndarray, tol: float, max_it: int
) -> list[SolveResult]:
    """Jacobi on several right-hand sides that each have their own reflectance (colour
    bands on the same form factors): column k solves (I − diag(ρ_k) K) x_k = b_k.

    arrival : K (CSR or ``ArrivalOperator``); reflectance : (n, m) ρ per column [-];
    b : (n, m) [lm/m²]. ``jacobi_blocks`` with a reflectance per column: K read once per
    sweep for all bands and groups, each column stopping at its own residual ``tol``."""
    return jacobi_blocks(arrival, reflectance, b, tol, max_it)


def gauss_seidel(a: sp.csr_matrix, b: np.ndarray, tol: float, max_it: int) -> SolveResult:
    lower = sp.tril(a, format="csr")
    upper = sp.triu(a, k=1, format="csr")
    x = sla.spsolve_triangular(lower, b, lower=True)
    res = relative_residual(a, b, x)
    it = 1
    while res > tol and it < max_it:
        x = sla.spsolve_triangular(lower, b - upper @ x, lower=True)
        it += 1
        res = relative_residual(a, b, x)
    _stop("gauss_seidel", it, res, tol, max_it)
    return SolveResult(x, it, res, "gauss_seidel")


def southwell(
    a: sp.csr_matrix,
    b: np.ndarray,
    area_m2: np.ndarray,
    tol: float,
    max_it: int,
    progress=None,
    on_exitance=None,
    report_every: float = 0.05,
) -> SolveResult:
    """Progressive refinement; ``max_it`` counts sweeps of n shots.

    The residual's squared norm is kept up to date shot by shot (each shot changes only
    the entries of one column of A: O(column length), independent of n), and recomputed
    exactly once per sweep so that rounding cannot drift.

    Progress is the fraction of the unshot flux shot, 1 − U/U₀ with U = Σ A_j |r_j| [lm]
    (U₀ = Σ A_j |b_j|, r the unshot exitance): shooting patch j removes A_j r_j and hands
    on Σ_i A_i ρ_i K_ij r_j ≤ ρ_max A_j r_j, so for non-negative light U only falls. Each
    time it has fallen by another ``report_every`` of U₀, ``progress("solve", fraction)``
    is called and ``on_exitance(fraction, exitance_lm_m2 (n,))`` is handed a copy of the
    exitance shot so far [lm/m²] (an intermediate answer: it converges to the solution).
    """
    n = len(b)
    cols = a.tocsc()
    d = a.diagonal()
    x = np.zeros(n)
    r = b.astype(float).copy()
    nb = np.linalg.norm(b)
    area = np.asarray(area_m2, dtype=float)
    shots = 0
    limit = max_it * max(n, 1)
    r2 = float(r @ r)
    target2 = (tol * nb) ** 2
    u0 = float(area @ np.abs(r))
    u = u0
    watching = (progress is not None or on_exitance is not None) and u0 > 0
    next_report = report_every
    while r2 > target2 and shots < limit:
        j = int(np.argmax(np.abs(r) * area))
        delta = r[j] / d[j]
        x[j] += delta
        lo, hi = cols.indptr[j], cols.indptr[j + 1]
        rows = cols.indices[lo:hi]
        old = r[rows]
        new = old - cols.data[lo:hi] * delta
        r[rows] = new
        r2 += float(new @ new - old @ old)
        shots += 1
        if shots % max(n, 1) == 0:
            r2 = float(r @ r)
        if watching:
            u += float(area[rows] @ (np.abs(new) - np.abs(old)))
            if shots % max(n, 1) == 0:
                u = float(area @ np.abs(r))
            fraction = 1.0 - u / u0
            if fraction >= next_report:
                _report(progress, on_exitance, fraction, x)
                next_report = (np.floor(fraction / report_every) + 1) * report_every
    res = relative_residual(a, b, x)
    _stop("southwell", shots, res, tol, limit)
    if watching:
        _report(progress, on_exitance, 1.0 - float(area @ np.abs(r)) / u0, x)
    return SolveResult(x, shots, res, "southwell")


def _report(progress, on_exitance, fraction: float, x: np.ndarray) -> None:
    if progress is not None:
        progress("solve", min(1.0, max(0.0, fraction)))
    if on_exitance is not None:
        on_exitance(fraction, x.copy())


def direct(a: sp.csr_matrix, b: np.ndarray) -> SolveResult:
    if a.shape[0] > DIRECT_MAX_PATCHES:
        from .errors import ResourceLimitError

        raise ResourceLimitError(
            f"the direct solver is for small scenes: {a.shape[0]} patches > {DIRECT_MAX_PATCHES}",
            limit="direct_solver_patches",
            requested=a.shape[0],
            allowed=DIRECT_MAX_PATCHES,
        )
    x = sla.spsolve(a.tocsc(), b)
    return SolveResult(x, 1, relative_residual(a, b, x), "direct")


def solve_radiosity(
    arrival: sp.csr_matrix,
    reflectance: np.ndarray,
    direct_lx: np.ndarray,
    emission_lm_m2: np.ndarray | None = None,
    *,
    area_m2: np.ndarray,
    solver: str = "jacobi",
    tolerance: float = 1e-6,
    max_iterations: int = 10_000,
    progress=None,
    on_exitance=None,
) -> SolveResult:
    """Exitance B [lm/m²] from the arrival operator K, reflectance ρ and direct light E₀ [lx].

    ``progress(stage, fraction)`` and ``on_exitance(fraction, exitance_lm_m2)``: with the
    ``southwell`` solver, the fraction of unshot flux shot and the intermediate exitance,
    every 5 % of it (see ``southwell``); the other solvers do not report."""
    rho = np.asarray(reflectance, dtype=float)
    b = rho * np.asarray(direct_lx, dtype=float)
    if emission_lm_m2 is not None:
        b = b + emission_lm_m2
    a = system_matrix(arrival, rho)
    if solver == "jacobi":
        return jacobi(a, b, tolerance, max_iterations)
    if solver == "gauss_seidel":
        return gauss_seidel(a, b, tolerance, max_iterations)
    if solver == "southwell":
        return southwell(a, b, area_m2, tolerance, max_iterations, progress, on_exitance)
    if solver == "direct":
        return direct(a, b)
    if solver == "gmres":
        return gmres_blocks(arrival, rho, b[:, None], tolerance, max_iterations)[0]
    raise ValueError(f"unknown solver {solver!r}")


BLOCK_SOLVERS = {"jacobi": jacobi_blocks, "gmres": gmres_blocks}
"""Solvers that take a block of right-hand sides on an ``ArrivalOperator`` (K applied
without forming A): ``f(arrival, reflectance, b (n, k), tol, max_it) -> [SolveResult]``."""
