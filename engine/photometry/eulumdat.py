"""EULUMDAT (.ldt) photometric files.

One value per line, at fixed line numbers (1-based):

     1 company             2 type indicator Ityp   3 symmetry indicator Isym (0–4)
     4 Mc, C planes        5 Dc [deg]              6 Ng, γ angles per plane
     7 Dg [deg]            8 report number         9 luminaire name
    10 luminaire number   11 file name            12 date / user
    13–15 luminaire length, width, height [mm]
    16 luminous area length (diameter) [mm], along C0–C180
    17 luminous area width [mm], along C90–C270 (0: round)
    18–21 luminous area height in C0, C90, C180, C270 [mm]
    22 downward flux fraction [%]   23 light output ratio LOR [%]
    24 conversion factor for intensities   25 tilt during measurement [deg]
    26 n, standard sets of lamps (1–20), then n lines each of: number of lamps,
       lamp type, total lamp flux [lm], colour temperature, colour rendering, wattage
       including ballast [W]
    then 10 direct ratios, Mc C angles, Ng γ angles, and the intensities [cd/klm]
    of the stored C planes, plane after plane.

Stored C planes by Isym: 0 all Mc (0 ≤ C < 360); 1 one plane (rotational symmetry);
2 the Mc/2 + 1 planes 0..180 (mirror about C0–C180); 3 the Mc/2 + 1 planes 90..270
(mirror about C90–C270); 4 the Mc/4 + 1 planes 0..90 (both mirrors).

Choices: intensities are scaled by the flux of the first lamp set and the conversion
factor (line 24), I [cd] = value × Φ_lamps / 1000 × factor. A negative number of lamps
(the convention some tools use for absolute photometry, where the "lamp" flux is the
luminaire flux and LOR = 100 %) is read as its magnitude; the scaling is the same.
A decimal comma ("0,85") is accepted. Non-blank lines after the intensities are an error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.errors import PhotometryError
from engine.photometry._text import (
    MAX_VALUES,
    as_int,
    check_ascending,
    check_count,
    parse_float,
    split_lines,
)
from engine.photometry.distribution import IntensityDistribution, LuminousOpening, expand_c_symmetry

MM_M = 1e-3

_SYMMETRY = {0: "none", 1: "rotational", 2: "c0_c180", 3: "c90_c270", 4: "quadrant"}


@dataclass(frozen=True)
class LampSet:
    """One standard set of lamps."""

    count: int
    kind: str
    flux_lm: float
    colour_temperature: str
    colour_rendering: str
    power_w: float


@dataclass(frozen=True, eq=False)
class LdtFile:
    """The content of a EULUMDAT file as written (mm, cd/klm, stored planes only)."""

    company: str
    type_indicator: int
    symmetry: int
    mc: int
    dc_deg: float
    ng: int
    dg_deg: float
    luminaire_name: str
    luminaire_number: str
    dimensions_mm: tuple[float, float, float]
    luminous_mm: tuple[float, float]
    luminous_heights_mm: tuple[float, float, float, float]
    downward_flux_fraction_pct: float
    lor_pct: float
    conversion_factor: float
    tilt_deg: float
    lamps: tuple[LampSet, ...]
    direct_ratios: np.ndarray
    c_deg: np.ndarray
    gamma_deg: np.ndarray
    stored_c_deg: np.ndarray
    intensities_cd_klm: np.ndarray
    """(k, ng) intensities of the stored planes [cd/klm]."""


class _Lines:
    """Sequential reader of one value per line, reporting 1-based line numbers."""

    def __init__(self, lines: list[str]):
        while lines and not lines[-1].strip():
            lines = lines[:-1]
        self.lines = lines
        self.pos = 0

    def text(self, field: str) -> str:
        if self.pos >= len(self.lines):
            raise PhotometryError(f"file ends before {field}", line=len(self.lines) + 1, field=field)
        self.pos += 1
        return self.lines[self.pos - 1].strip()

    def float(self, field: str) -> float:
        s = self.text(field)
        return parse_float(s, line=self.pos, field=field, decimal_comma=True)

    def int(self, field: str) -> int:
        value = self.float(field)
        return as_int(value, line=self.pos, field=field)

    def floats(self, n: int, field: str) -> tuple[np.ndarray, np.ndarray]:
        """n values, one per line: values (n,) and their lines (n,)."""
        if len(self.lines) - self.pos < n:
            have = len(self.lines) - self.pos
            raise PhotometryError(
                f"file ends after {have} of {n} values of {field}",
                line=len(self.lines) + 1,
                field=field,
            )
        start = self.pos + 1
        values = np.array([self.float(f"{field} [{k + 1}]") for k in range(n)])
        return values, np.arange(start, start + n)


def read_ldt(text: str) -> IntensityDistribution:
    """Parse EULUMDAT text into an absolute C-γ distribution. Raises PhotometryError."""
    return ldt_distribution(parse_ldt(text))


def parse_ldt(text: str) -> LdtFile:
    """Parse EULUMDAT text into an :class:`LdtFile`. Raises PhotometryError naming the line."""
    if not isinstance(text, str):
        raise PhotometryError("EULUMDAT content must be text")
    r = _Lines(split_lines(text))
    company = r.text("company identification")
    ityp = r.int("type indicator Ityp")
    if ityp not in (0, 1, 2, 3):
        raise PhotometryError(
            f"type indicator must be 0–3, got {ityp}", line=r.pos, field="type indicator Ityp"
        )
    isym = r.int("symmetry indicator Isym")
    if isym not in _SYMMETRY:
        raise PhotometryError(
            f"symmetry indicator must be 0–4, got {isym}",
            line=r.pos,
            field="symmetry indicator Isym",
        )
    mc = check_count(r.int("number of C planes Mc"), line=r.pos + 0, field="number of C planes Mc")
    mc_line = r.pos
    dc = r.float("C plane distance Dc")
    ng = check_count(r.int("number of gamma angles Ng"), line=r.pos, field="number of gamma angles Ng")
    dg = r.float("gamma distance Dg")
    stored = {0: mc, 1: 1, 2: mc // 2 + 1, 3: mc // 2 + 1, 4: mc // 4 + 1}[isym]
    if (isym in (2, 3) and mc % 2) or (isym == 4 and mc % 4):
        raise PhotometryError(
            f"Mc = {mc} planes cannot carry symmetry {isym}",
            line=mc_line,
            field="number of C planes Mc",
        )
    if stored * ng > MAX_VALUES:
        raise PhotometryError(
            f"{stored} × {ng} intensities exceed the limit of {MAX_VALUES}",
            line=mc_line,
            field="number of C planes Mc",
        )
    r.text("measurement report number")
    name = r.text("luminaire name")
    number = r.text("luminaire number")
    r.text("file name")
    r.text("date / user")
    dims = tuple(r.float(f) for f in ("luminaire length", "luminaire width", "luminaire height"))
    lum = (r.float("luminous area length"), r.float("luminous area width"))
    heights = tuple(r.float(f"luminous area height C{c}") for c in (0, 90, 180, 270))
    for k, v in enumerate(dims + lum + heights):
        if v < 0:
            raise PhotometryError("dimensions must be ≥ 0 [mm]", line=13 + k, field="dimensions")
    dff = r.float("downward flux fraction")
    lor = r.float("light output ratio")
    conv = r.float("conversion factor")
    if conv <= 0:
        raise PhotometryError("conversion factor must be > 0", line=r.pos, field="conversion factor")
    tilt = r.float("tilt of luminaire during measurement")
    n_sets = r.int("number of lamp sets")
    check_count(n_sets, line=r.pos, field="number of lamp sets", maximum=20)
    counts = [r.int(f"number of lamps, set {k + 1}") for k in range(n_sets)]
    kinds = [r.text(f"type of lamps, set {k + 1}") for k in range(n_sets)]
    fluxes = []
    for k in range(n_sets):
        fluxes.append(r.float(f"total lamp flux, set {k + 1}"))
        if fluxes[-1] <= 0:
            raise PhotometryError(
                "lamp flux must be > 0 [lm]", line=r.pos, field=f"total lamp flux, set {k + 1}"
            )
    cct = [r.text(f"colour temperature, set {k + 1}") for k in range(n_sets)]
    cri = [r.text(f"colour rendering index, set {k + 1}") for k in range(n_sets)]
    watts = []
    for k in range(n_sets):
        watts.append(r.float(f"wattage, set {k + 1}"))
        if watts[-1] < 0:
            raise PhotometryError("wattage must be ≥ 0 [W]", line=r.pos, field=f"wattage, set {k + 1}")
    lamps = tuple(
        LampSet(abs(c), t, f, ct, cr, w)
        for c, t, f, ct, cr, w in zip(counts, kinds, fluxes, cct, cri, watts, strict=True)
    )
    ratios, _ = r.floats(10, "direct ratios")
    c_deg, c_lines = r.floats(mc, "C angles")
    check_ascending(c_deg, 0.0, 360.0, lines=c_lines, field="C angles")
    if isym == 0 and mc > 1 and c_deg[-1] >= 360.0:
        raise PhotometryError(
            "C angles must be below 360 deg", line=int(c_lines[-1]), field=f"C angles [{mc}]"
        )
    g_deg, g_lines = r.floats(ng, "gamma angles")
    check_ascending(g_deg, 0.0, 180.0, lines=g_lines, field="gamma angles")
    stored_c = _stored_planes(isym, c_deg, stored, c_lines)
    values, v_lines = r.floats(stored * ng, "luminous intensities")
    if np.any(values < 0):
        k = int(np.argmax(values < 0))
        raise PhotometryError(
            f"negative intensity {values[k]:g}",
            line=int(v_lines[k]),
            field=f"luminous intensities [{k + 1}]",
        )
    if r.pos < len(r.lines):
        raise PhotometryError(
            "unexpected lines after the intensities (do Mc, Ng and Isym match the data?)",
            line=r.pos + 1,
            field="luminous intensities",
        )
    return LdtFile(
        company=company,
        type_indicator=ityp,
        symmetry=isym,
        mc=mc,
        dc_deg=dc,
        ng=ng,
        dg_deg=dg,
        luminaire_name=name,
        luminaire_number=number,
        dimensions_mm=dims,
        luminous_mm=lum,
        luminous_heights_mm=heights,
        downward_flux_fraction_pct=dff,
        lor_pct=lor,
        conversion_factor=conv,
        tilt_deg=tilt,
        lamps=lamps,
        direct_ratios=ratios,
        c_deg=c_deg,
        gamma_deg=g_deg,
        stored_c_deg=stored_c,
        intensities_cd_klm=values.reshape(stored, ng),
    )


def _stored_planes(isym: int, c_deg: np.ndarray, stored: int, lines: np.ndarray) -> np.ndarray:
    """The C angles of the planes the file stores, checked against the symmetry."""
    if isym == 1:
        return c_deg[:1]
    if isym == 3:
        pick = (c_deg >= 90.0 - 1e-9) & (c_deg <= 270.0 + 1e-9)
        sel = c_deg[pick]
        ok = sel.size == stored and abs(sel[0] - 90) < 1e-6 and abs(sel[-1] - 270) < 1e-6
        expect = "90..270"
    else:
        sel = c_deg[:stored]
        end = {0: None, 2: 180.0, 4: 90.0}[isym]
        ok = abs(sel[0]) < 1e-6 and (end is None or abs(sel[-1] - end) < 1e-6)
        expect = {0: "from 0", 2: "0..180", 4: "0..90"}[isym]
    if not ok:
        raise PhotometryError(
            f"C angles do not give the {stored} planes {expect} that symmetry {isym} stores",
            line=int(lines[0]),
            field="C angles",
        )
    return sel


def ldt_distribution(f: LdtFile) -> IntensityDistribution:
    """The absolute C-γ distribution of a parsed file (symmetry expanded, [cd], [m])."""
    lamp = f.lamps[0]
    table = f.intensities_cd_klm * (lamp.flux_lm / 1000.0) * f.conversion_factor
    c, full = expand_c_symmetry(f.stored_c_deg, table, _SYMMETRY[f.symmetry])
    length, width = (v * MM_M for v in f.luminous_mm)
    height = float(np.mean(f.luminous_heights_mm)) * MM_M
    if length == 0 and width == 0:
        opening = LuminousOpening(height_m=height)
    elif width == 0:
        opening = LuminousOpening(length_m=length, width_m=length, height_m=height, shape="round")
    else:
        opening = LuminousOpening(length_m=length, width_m=width, height_m=height, shape="rectangular")
    return IntensityDistribution(
        c_angles_deg=c,
        gamma_angles_deg=f.gamma_deg,
        table_cd=full,
        lamp_flux_lm=lamp.flux_lm,
        input_power_w=lamp.power_w if lamp.power_w > 0 else None,
        opening=opening,
        label=" ".join(v for v in (f.company, f.luminaire_name, f.luminaire_number) if v),
    )


# ----------------------------------------------------------------------- writer


def _step(values: np.ndarray) -> float:
    d = np.diff(values)
    return float(d[0]) if d.size and np.allclose(d, d[0], atol=1e-9) else 0.0


def write_ldt(dist: IntensityDistribution) -> str:
    """EULUMDAT text of a distribution (Isym 1 when rotationally symmetric, else 0).

    Intensities are written in cd/klm of the lamp flux (the distribution's own flux for
    absolute photometry, with LOR = 100 %), so reading the text back gives the same [cd].
    """
    c_all, g, table = dist.c_angles_deg, dist.gamma_angles_deg, dist.table_cd
    rotational = np.allclose(table, table[:1], rtol=1e-12, atol=0)
    c = np.array([0.0]) if rotational else c_all[:-1]
    rows = table[:1] if rotational else table[:-1]
    total = dist.total_flux_lm()
    flux = dist.lamp_flux_lm or total
    if flux <= 0:
        raise PhotometryError("cannot write a distribution without flux as EULUMDAT")
    o = dist.opening
    length_mm = o.length_m * 1000
    width_mm = 0.0 if o.shape == "round" else o.width_m * 1000
    height_mm = o.height_m * 1000
    lines = [
        "Heliodon export",
        "1" if rotational else "0",
        "1" if rotational else "0",
        str(c.size),
        f"{_step(c_all) if not rotational else 0:.6g}",
        str(g.size),
        f"{_step(g):.6g}",
        "",
        (dist.label or "unnamed")[:78],
        "",
        "",
        "",
        f"{length_mm:.6g}",
        f"{width_mm:.6g}",
        f"{height_mm:.6g}",
        f"{length_mm:.6g}",
        f"{width_mm:.6g}",
        *[f"{height_mm:.6g}"] * 4,
        f"{100 * dist.downward_flux_fraction():.6g}",
        f"{100 * total / flux:.6g}",
        "1",
        "0",
        "1",
        "1" if dist.lamp_flux_lm else "-1",
        "unknown",
        f"{flux:.8g}",
        "",
        "",
        f"{dist.input_power_w or 0:.6g}",
        *["0"] * 10,
        *[f"{v:.7g}" for v in c],
        *[f"{v:.7g}" for v in g],
        *[f"{v:.7g}" for v in (rows * 1000.0 / flux).ravel()],
    ]
    return "\r\n".join(lines) + "\r\n"
