"""The common luminous intensity distribution I(C, γ) [cd] behind every photometric source.

Coordinate system (CIE C-γ, the IES "Type C" system): γ is the angle from the luminaire's
nadir (its aim), C the angle of the half-plane containing the direction, counter-clockwise
from C0 towards C90 seen from behind the luminaire looking along the aim. Where the
luminaire is placed in a scene, ``engine.photometry.frame`` maps C0 / C90 / nadir to world
axes.

Interpolation is bilinear in (C, γ), periodic in C. Bilinear interpolation is a convex
combination of the four neighbouring samples, so it never overshoots (no negative
candela, no peak above the measured peak), and it is continuous, which is all a measured
table supports; smoother schemes (cubic, PCHIP) change little at the 1–5° steps of
photometric files and the bilinear one lets ``total_flux_lm`` integrate the interpolant
*exactly* (closed form in γ, trapezoid in C), so the flux and the intensities the
direct-light step uses are one consistent model.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from engine.errors import PhotometryError

OpeningShape = Literal["point", "rectangular", "round"]

_ANGLE_EPS_DEG = 1e-9


@dataclass(frozen=True)
class LuminousOpening:
    """The luminous opening of a luminaire [m].

    ``length_m`` runs along the C0–C180 axis, ``width_m`` along C90–C270 and ``height_m``
    along the aim. A round opening has diameter ``length_m`` (= ``width_m``); a ``point``
    opening has zero length and width.
    """

    length_m: float = 0.0
    width_m: float = 0.0
    height_m: float = 0.0
    shape: OpeningShape = "point"

    @property
    def area_m2(self) -> float:
        """Area of the opening seen from the nadir [m²]."""
        if self.shape == "round":
            return float(np.pi / 4 * self.length_m * self.width_m)
        return float(self.length_m * self.width_m)


@dataclass(frozen=True)
class TiltData:
    """IES TILT=INCLUDE data: lamp output factors against the luminaire's tilt.

    ``geometry`` is the LM-63 lamp-to-luminaire geometry code (1 vertical base-up or
    base-down lamp, 2 horizontal lamp that tilts in its own axis' plane, 3 horizontal
    lamp that tilts across it); ``angles_deg`` (k,) ascending; ``factors`` (k,).
    """

    geometry: int
    angles_deg: np.ndarray
    factors: np.ndarray

    def factor(self, tilt_deg: float) -> float:
        """Lamp output factor at a tilt [deg] (linear interpolation, held at the ends)."""
        return float(np.interp(tilt_deg, self.angles_deg, self.factors))


@dataclass(frozen=True, eq=False)
class IntensityDistribution:
    """A luminaire's absolute intensity distribution in the C-γ system.

    Attributes
    ----------
    c_angles_deg : (nc,) float
        C angles [deg], strictly ascending from 0 to 360 inclusive (row 360 equals row 0);
        symmetry in the source file is already expanded.
    gamma_angles_deg : (ng,) float
        γ angles [deg], strictly ascending within [0, 180]. The intensity is zero outside
        [gamma_angles_deg[0], gamma_angles_deg[-1]].
    table_cd : (nc, ng) float
        Absolute intensity [cd] of the luminaire as specified: candela multiplier,
        ballast factors applied, relative photometry scaled by the lamp flux.
    lamp_flux_lm : float | None
        Flux of the bare lamps under the same operating conditions [lm]; None for
        absolute photometry (LM-63 lumens per lamp = −1).
    input_power_w : float | None
        Input power of the luminaire [W] where the file gives it.
    opening : LuminousOpening
        Luminous opening [m].
    label : str
        Free text (manufacturer, catalogue number) for reports.
    tilt : TiltData | None
        IES tilt data, not applied to ``table_cd``.
    """

    c_angles_deg: np.ndarray
    gamma_angles_deg: np.ndarray
    table_cd: np.ndarray
    lamp_flux_lm: float | None = None
    input_power_w: float | None = None
    opening: LuminousOpening = field(default_factory=LuminousOpening)
    label: str = ""
    tilt: TiltData | None = None

    def __post_init__(self) -> None:
        c = np.asarray(self.c_angles_deg, dtype=float)
        g = np.asarray(self.gamma_angles_deg, dtype=float)
        t = np.asarray(self.table_cd, dtype=float)
        if c.ndim != 1 or c.size < 2 or abs(c[0]) > 1e-6 or abs(c[-1] - 360.0) > 1e-6:
            raise PhotometryError("C angles must run from 0 to 360 [deg]", field="C angles")
        if np.any(np.diff(c) <= 0):
            raise PhotometryError("C angles must be strictly ascending", field="C angles")
        if g.ndim != 1 or g.size < 1 or g[0] < -1e-6 or g[-1] > 180 + 1e-6:
            raise PhotometryError("γ angles must lie in [0, 180] [deg]", field="gamma angles")
        if np.any(np.diff(g) <= 0):
            raise PhotometryError("γ angles must be strictly ascending", field="gamma angles")
        if t.shape != (c.size, g.size):
            raise PhotometryError(
                f"intensity table has shape {t.shape}, expected {(c.size, g.size)}",
                field="intensities",
            )
        if not np.all(np.isfinite(t)) or np.any(t < 0):
            raise PhotometryError("intensities must be finite and ≥ 0", field="intensities")
        for name, arr in (("c_angles_deg", c), ("gamma_angles_deg", g), ("table_cd", t)):
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # ---------------------------------------------------------------- evaluation

    def intensity_cd(self, c_deg, gamma_deg) -> np.ndarray:
        """Intensity [cd] at C angles ``c_deg`` and γ angles ``gamma_deg`` [deg].

        Broadcasts its arguments; C is taken modulo 360, γ outside the table is dark.
        """
        c = np.mod(np.asarray(c_deg, dtype=float), 360.0)
        g = np.asarray(gamma_deg, dtype=float)
        c, g = np.broadcast_arrays(c, g)
        return _bilinear(self.c_angles_deg, self.gamma_angles_deg, self.table_cd, c, g)

    @property
    def max_intensity_cd(self) -> float:
        """Peak of the table [cd]."""
        return float(self.table_cd.max())

    # ---------------------------------------------------------------- integrals

    def total_flux_lm(self) -> float:
        """Luminous flux Φ = ∫∫ I(C, γ) sin γ dγ dC of the interpolated distribution [lm]."""
        return self.zonal_flux_lm(0.0, 180.0)

    def zonal_flux_lm(self, gamma_from_deg: float, gamma_to_deg: float) -> float:
        """Flux into the zone gamma_from ≤ γ ≤ gamma_to [lm] (exact for the interpolant)."""
        g = self.gamma_angles_deg
        lo = max(gamma_from_deg, g[0])
        hi = min(gamma_to_deg, g[-1])
        if hi <= lo:
            return 0.0
        inner = g[(g > lo) & (g < hi)]
        nodes = np.concatenate([[lo], inner, [hi]])
        values = self.intensity_cd(self.c_angles_deg[:, None], nodes[None, :])  # (nc, k)
        weights = _gamma_weights(np.radians(nodes))  # (k,)
        per_plane = values @ weights  # (nc,) ∫ I sinγ dγ per C plane [cd·sr/rad]
        c_rad = np.radians(self.c_angles_deg)
        return float(np.sum(0.5 * (per_plane[1:] + per_plane[:-1]) * np.diff(c_rad)))

    def downward_flux_fraction(self) -> float:
        """Fraction of the flux with γ < 90° (below the luminaire's horizontal)."""
        total = self.total_flux_lm()
        return self.zonal_flux_lm(0.0, 90.0) / total if total > 0 else 0.0

    def light_output_ratio(self) -> float | None:
        """Light output ratio Φ_luminaire / Φ_lamps; None for absolute photometry."""
        if self.lamp_flux_lm is None or self.lamp_flux_lm <= 0:
            return None
        return self.total_flux_lm() / self.lamp_flux_lm

    def efficacy_lm_w(self) -> float | None:
        """Luminaire efficacy [lm/W] where the input power is known."""
        if self.input_power_w is None or self.input_power_w <= 0:
            return None
        return self.total_flux_lm() / self.input_power_w

    # ---------------------------------------------------------------- changes

    def scaled(self, factor: float) -> IntensityDistribution:
        """The same luminaire with every intensity times ``factor`` (maintenance, dimming).

        The lamp flux scales with it, so the light output ratio is unchanged.
        """
        if not np.isfinite(factor) or factor < 0:
            raise PhotometryError(f"scale factor must be finite and ≥ 0, got {factor}")
        lamp = None if self.lamp_flux_lm is None else self.lamp_flux_lm * factor
        return replace(self, table_cd=self.table_cd * factor, lamp_flux_lm=lamp)

    def with_flux(self, flux_lm: float) -> IntensityDistribution:
        """The same shape rescaled to a total flux [lm]."""
        total = self.total_flux_lm()
        if total <= 0:
            raise PhotometryError("cannot rescale a distribution that emits no flux")
        return self.scaled(flux_lm / total)


# ------------------------------------------------------------------------ kernels


def _bracket(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index i with nodes[i] ≤ x ≤ nodes[i+1] and the fraction t along it; (…) shapes."""
    if nodes.size == 1:
        return np.zeros(x.shape, dtype=int), np.zeros(x.shape)
    i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    t = np.clip((x - nodes[i]) / (nodes[i + 1] - nodes[i]), 0.0, 1.0)
    return i, t


def _bilinear(
    c_nodes: np.ndarray, g_nodes: np.ndarray, table: np.ndarray, c: np.ndarray, g: np.ndarray
) -> np.ndarray:
    """Bilinear interpolation of ``table`` (nc, ng) at (c, g); zero outside the γ range."""
    ic, tc = _bracket(c_nodes, c)
    ig, tg = _bracket(g_nodes, g)
    jg = np.minimum(ig + 1, g_nodes.size - 1)
    top = table[ic, ig] * (1 - tg) + table[ic, jg] * tg
    bottom = table[ic + 1, ig] * (1 - tg) + table[ic + 1, jg] * tg
    out = top * (1 - tc) + bottom * tc
    inside = (g >= g_nodes[0] - _ANGLE_EPS_DEG) & (g <= g_nodes[-1] + _ANGLE_EPS_DEG)
    return np.where(inside, out, 0.0)


def _gamma_weights(nodes_rad: np.ndarray) -> np.ndarray:
    """Weights w (k,) with Σ w_j I_j = ∫ I(γ) sin γ dγ for I linear between the nodes."""
    w = np.zeros(nodes_rad.size)
    a, b = nodes_rad[:-1], nodes_rad[1:]
    h = b - a
    # ∫_a^b (γ−a)/h sinγ dγ = (sin b − sin a − h cos b) / h ; the rest of ∫ sin goes to a.
    to_b = (np.sin(b) - np.sin(a) - h * np.cos(b)) / h
    to_a = (np.cos(a) - np.cos(b)) - to_b
    np.add.at(w, np.arange(a.size), to_a)
    np.add.at(w, np.arange(a.size) + 1, to_b)
    return w


# ------------------------------------------------------------------- symmetry


def expand_c_symmetry(
    c_given_deg: np.ndarray, rows_cd: np.ndarray, symmetry: str
) -> tuple[np.ndarray, np.ndarray]:
    """Expand C planes given for one symmetric part to 0..360 inclusive.

    Parameters
    ----------
    c_given_deg : (k,) float
        Strictly ascending C angles of the given planes [deg].
    rows_cd : (k, ng) float
        Intensities of those planes.
    symmetry : {"none", "rotational", "c0_c180", "c90_c270", "quadrant"}
        "none": planes cover 0 ≤ C < 360 (or ≤ 360), periodic; "rotational": one plane;
        "c0_c180": mirror about the C0–C180 plane (given 0..180); "c90_c270": mirror about
        C90–C270 (given 90..270); "quadrant": both mirrors (given 0..90).

    Returns
    -------
    c_deg (nc,), table (nc, ng) with c_deg from 0 to 360 inclusive.
    """
    c_given = np.asarray(c_given_deg, dtype=float)
    rows = np.asarray(rows_cd, dtype=float)
    if symmetry == "rotational":
        return np.array([0.0, 360.0]), np.vstack([rows[0], rows[0]])
    images = {
        "none": lambda q: [q],
        "c0_c180": lambda q: [q, 360.0 - q],
        "c90_c270": lambda q: [q, 180.0 - q],
        "quadrant": lambda q: [q, 180.0 - q, 180.0 + q, 360.0 - q],
    }[symmetry]
    targets = np.unique(np.round(np.mod(np.concatenate([images(q) for q in c_given]), 360.0), 9))
    targets = (
        np.concatenate([targets, [360.0]]) if targets[0] < 1e-9 else np.concatenate([[0.0], targets, [360.0]])
    )
    source = _fold(targets, symmetry)
    table = np.empty((targets.size, rows.shape[1]))
    for j in range(rows.shape[1]):
        if symmetry == "none":
            # periodic: extend the given planes by one period on each side
            xp = np.concatenate([c_given - 360.0, c_given, c_given + 360.0])
            fp = np.tile(rows[:, j], 3)
            table[:, j] = np.interp(source, xp, fp)
        else:
            table[:, j] = np.interp(source, c_given, rows[:, j])
    targets[0], targets[-1] = 0.0, 360.0
    return targets, table


def _fold(c_deg: np.ndarray, symmetry: str) -> np.ndarray:
    """Map C angles [deg] into the given part of a symmetric distribution."""
    c = np.mod(c_deg, 360.0)
    if symmetry == "none":
        return c
    if symmetry == "c0_c180":
        return np.where(c <= 180.0, c, 360.0 - c)
    if symmetry == "c90_c270":
        return np.where((c >= 90.0) & (c <= 270.0), c, np.mod(180.0 - c, 360.0))
    if symmetry == "quadrant":
        half = np.where(c <= 180.0, c, 360.0 - c)
        return np.where(half <= 90.0, half, 180.0 - half)
    raise ValueError(symmetry)


# ------------------------------------------------------- types A and B → type C


def resample_type_ab(
    kind: Literal["A", "B"],
    h_deg: np.ndarray,
    v_deg: np.ndarray,
    table_cd: np.ndarray,
    *,
    c_step_deg: float = 1.0,
    gamma_step_deg: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Resample a Type A or B table onto a C-γ grid.

    Axis convention, in the luminaire frame (x₀ = C0, y₀ = C90, n = nadir = aim); for
    both types the direction H = 0, V = 0 is the LM-63 "photometric zero":

    - Type B: the planes share the horizontal polar axis y₀; H is the plane angle about
      y₀ (H = 0 contains the nadir, positive H towards x₀) and V the latitude towards
      +y₀:  d = cos V (sin H x₀ + cos H n) + sin V y₀.
    - Type A: the planes share the vertical polar axis n; V is the elevation above the
      horizontal (nadir at V = −90) and H the azimuth, clockwise seen from above (LM-63),
      with H = 0 along x₀:  d = cos V (cos H x₀ − sin H y₀) − sin V n.

    Parameters
    ----------
    h_deg : (nh,) ascending horizontal angles within [−180, 180] (laterally symmetric
        data given for 0..H_max are mirrored to −H_max..H_max before the call).
    v_deg : (nv,) ascending vertical angles within [−90, 90].
    table_cd : (nh, nv) intensities [cd], zero is assumed outside the given ranges.

    Returns
    -------
    c_deg (nc,), gamma_deg (ng,), table (nc, ng) on a regular grid.
    """
    c = np.linspace(0.0, 360.0, round(360.0 / c_step_deg) + 1)
    g = np.linspace(0.0, 180.0, round(180.0 / gamma_step_deg) + 1)
    cr, gr = np.meshgrid(np.radians(c), np.radians(g), indexing="ij")
    x = np.sin(gr) * np.cos(cr)  # component along x₀
    y = np.sin(gr) * np.sin(cr)  # along y₀
    z = np.cos(gr)  # along n
    if kind == "B":
        v = np.degrees(np.arcsin(np.clip(y, -1.0, 1.0)))
        h = np.degrees(np.arctan2(x, z))
    else:
        v = np.degrees(np.arcsin(np.clip(-z, -1.0, 1.0)))
        h = np.degrees(np.arctan2(-y, x))
    values = _grid_linear(np.asarray(h_deg, float), np.asarray(v_deg, float), table_cd, h, v)
    return c, g, values


def _grid_linear(hn, vn, table, h, v) -> np.ndarray:
    """Bilinear interpolation on a (nh, nv) grid, zero outside it."""
    if hn.size == 1 or vn.size == 1:
        raise PhotometryError("Type A/B photometry needs at least two angles each way")
    ih, th = _bracket(hn, h)
    iv, tv = _bracket(vn, v)
    out = (
        table[ih, iv] * (1 - th) * (1 - tv)
        + table[ih + 1, iv] * th * (1 - tv)
        + table[ih, iv + 1] * (1 - th) * tv
        + table[ih + 1, iv + 1] * th * tv
    )
    eps = 1e-9
    inside = (h >= hn[0] - eps) & (h <= hn[-1] + eps) & (v >= vn[0] - eps) & (v <= vn[-1] + eps)
    return np.where(inside, out, 0.0)


# ------------------------------------------------------------- analytic sources


def _rotational(gamma_deg: np.ndarray, values_cd: np.ndarray, label: str) -> IntensityDistribution:
    return IntensityDistribution(
        c_angles_deg=np.array([0.0, 360.0]),
        gamma_angles_deg=gamma_deg,
        table_cd=np.vstack([values_cd, values_cd]),
        label=label,
    )


def isotropic(intensity_cd: float) -> IntensityDistribution:
    """I(γ) = I₀ in every direction: Φ = 4π I₀ [lm]."""
    g = np.array([0.0, 180.0])
    return _rotational(g, np.full(2, float(intensity_cd)), "isotropic")


def cosine_power(peak_cd: float, exponent: float, *, gamma_step_deg: float = 0.25) -> IntensityDistribution:
    """I(γ) = I₀ cosⁿ γ for γ ≤ 90°, dark above: Φ = 2π I₀ / (n + 1) [lm].

    Tabulated every ``gamma_step_deg`` (which must divide 90); the bilinear interpolant's
    flux is within 1e-4 of the closed form for n ≤ 20 at the default step.
    """
    if exponent < 0 or not np.isfinite(exponent):
        raise PhotometryError(f"cosine exponent must be ≥ 0, got {exponent}")
    g = np.linspace(0.0, 180.0, round(180.0 / gamma_step_deg) + 1)
    values = float(peak_cd) * np.clip(np.cos(np.radians(g)), 0.0, None) ** exponent
    values[g > 90.0] = 0.0
    return _rotational(g, values, f"cos^{exponent:g}")


def lambertian(peak_cd: float) -> IntensityDistribution:
    """I(γ) = I₀ cos γ for γ ≤ 90°: Φ = π I₀ [lm]."""
    dist = cosine_power(peak_cd, 1.0)
    return replace(dist, label="lambertian")
