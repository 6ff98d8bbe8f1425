"""IES LM-63 photometric files (1986, 1991, 1995, 2002 and 2019 variants).

Layout: an optional header line (``IESNA91``, ``IESNA:LM-63-1995``, ``IESNA:LM-63-2002``,
``IES:LM-63-2019``; a 1986 file has none), keyword lines ``[KEY] value`` (``[MORE]``
continues the previous one; a 1986 file has free text), the ``TILT=`` line, then numbers
separated by blanks, commas or line ends:

    lamps, lumens per lamp (−1: absolute photometry), candela multiplier,
    vertical count, horizontal count, photometric type (1 C, 2 B, 3 A),
    units (1 feet, 2 metres), width, length, height of the luminous opening,
    ballast factor, ballast-lamp factor (1986/1991; "future use" / file generation type
    from 1995 on, then ignored), input watts,
    vertical angles, horizontal angles, candela per horizontal angle.

Choices where the standard leaves room, so that no file is silently misread:

- ``TILT=<file name>`` refers to a file a scene cannot supply: PhotometryError naming the
  line (embed the data with ``TILT=INCLUDE``, or use ``TILT=NONE``).
- ``TILT=INCLUDE`` data are parsed and kept on the distribution (``tilt``), not applied:
  they depend on how the luminaire is tilted in the scene.
- Numbers after the candela table are an error (they mean the declared counts are wrong).
- Negative candela values are an error.
- Width runs along the C90–C270 axis, length along C0–C180. A negative width or length
  means a round (circular or elliptical) opening of that diameter.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from engine.errors import PhotometryError
from engine.photometry._text import (
    MAX_VALUES,
    Tokens,
    check_ascending,
    check_count,
    split_lines,
)
from engine.photometry.distribution import (
    IntensityDistribution,
    LuminousOpening,
    TiltData,
    expand_c_symmetry,
    resample_type_ab,
)

FOOT_M = 0.3048
"""One international foot [m]."""

_HEADER = re.compile(r"^\s*IES(?:NA)?\s*:?\s*LM-63-(\d{4})", re.IGNORECASE)
_KEYWORD = re.compile(r"^\s*\[([^\]]*)\]\s*(.*)$")


@dataclass(frozen=True, eq=False)
class IesFile:
    """The content of an LM-63 file as written (file units, no symmetry expanded).

    ``candela`` is (nh, nv): one row per horizontal angle.
    """

    version: str
    keywords: dict[str, str]
    tilt: TiltData | None
    n_lamps: int
    lumens_per_lamp: float
    candela_multiplier: float
    photometric_type: int
    units: int
    width: float
    length: float
    height: float
    ballast_factor: float
    ballast_lamp_factor: float
    input_watts: float
    vertical_deg: np.ndarray
    horizontal_deg: np.ndarray
    candela: np.ndarray
    lines: dict[str, int] = field(default_factory=dict)
    """1-based line of each block (for later errors)."""


def read_ies(text: str) -> IntensityDistribution:
    """Parse LM-63 text into an absolute C-γ distribution. Raises PhotometryError."""
    return ies_distribution(parse_ies(text))


def _version(first: str) -> str:
    m = _HEADER.match(first)
    if m:
        return m.group(1)
    if first.strip().upper().startswith("IESNA91"):
        return "1991"
    return "1986"


def parse_ies(text: str) -> IesFile:
    """Parse LM-63 text into an :class:`IesFile`. Raises PhotometryError naming the line."""
    if not isinstance(text, str):
        raise PhotometryError("IES content must be text")
    lines = split_lines(text)
    first = next((ln for ln in lines if ln.strip()), "")
    version = _version(first)
    keywords: dict[str, str] = {}
    last_key = None
    tilt_index = None
    for k, raw in enumerate(lines):
        s = raw.strip()
        if s.upper().startswith("TILT"):
            tilt_index = k
            break
        m = _KEYWORD.match(s)
        if m:
            key, value = m.group(1).strip().upper(), m.group(2).strip()
            if key == "MORE" and last_key is not None:
                keywords[last_key] = (keywords[last_key] + "\n" + value).strip()
            else:
                keywords[key] = value
                last_key = key
    if tilt_index is None:
        raise PhotometryError("no TILT= line found", line=max(len(lines), 1), field="TILT")
    tilt_line = tilt_index + 1
    tilt_text = lines[tilt_index].strip()
    m = re.match(r"^TILT\s*=\s*(.*)$", tilt_text, re.IGNORECASE)
    if not m or not m.group(1).strip():
        raise PhotometryError(
            f"expected TILT=NONE, TILT=INCLUDE or TILT=<file>, got {tilt_text[:40]!r}",
            line=tilt_line,
            field="TILT",
        )
    tilt_value = m.group(1).strip()
    tokens = Tokens(lines[tilt_index + 1 :], first_line=tilt_line + 1)
    tilt = None
    if tilt_value.upper() == "INCLUDE":
        tilt = _parse_tilt(tokens)
    elif tilt_value.upper() != "NONE":
        raise PhotometryError(
            f"TILT={tilt_value[:60]} names an external tilt file, which a scene cannot "
            "supply; embed it with TILT=INCLUDE or use TILT=NONE",
            line=tilt_line,
            field="TILT",
        )
    blocks: dict[str, int] = {"TILT": tilt_line}

    blocks["lamps"] = tokens.line()
    n_lamps = tokens.int("number of lamps")
    check_count(n_lamps, line=blocks["lamps"], field="number of lamps", maximum=10_000)
    line = tokens.line()
    lumens = tokens.float("lumens per lamp")
    if lumens < 0 and lumens != -1:
        raise PhotometryError(
            "lumens per lamp must be > 0, or −1 for absolute photometry",
            line=line,
            field="lumens per lamp",
        )
    line = tokens.line()
    multiplier = tokens.float("candela multiplier")
    if multiplier <= 0:
        raise PhotometryError("candela multiplier must be > 0", line=line, field="candela multiplier")
    line = tokens.line()
    nv = check_count(tokens.int("number of vertical angles"), line=line, field="number of vertical angles")
    line = tokens.line()
    nh = check_count(
        tokens.int("number of horizontal angles"), line=line, field="number of horizontal angles"
    )
    if nv * nh > MAX_VALUES:
        raise PhotometryError(
            f"{nv} × {nh} candela values exceed the limit of {MAX_VALUES}",
            line=line,
            field="number of horizontal angles",
        )
    ptype = tokens.choice("photometric type", (1, 2, 3), "1 (C), 2 (B) or 3 (A)")
    units = tokens.choice("units type", (1, 2), "1 (feet) or 2 (metres)")
    width = tokens.float("width")
    length = tokens.float("length")
    height = tokens.float("height")
    line = tokens.line()
    ballast = tokens.float("ballast factor")
    if ballast <= 0:
        raise PhotometryError("ballast factor must be > 0", line=line, field="ballast factor")
    line = tokens.line()
    second = tokens.float("ballast-lamp factor" if version in ("1986", "1991") else "future use")
    blf = second if version in ("1986", "1991") else 1.0
    if blf <= 0:
        raise PhotometryError(
            "ballast-lamp photometric factor must be > 0", line=line, field="ballast-lamp factor"
        )
    watts = tokens.float("input watts")

    vertical = tokens.floats(nv, "vertical angles")
    blocks["vertical angles"] = int(tokens.block_lines[0])
    v_range = (0.0, 180.0) if ptype == 1 else (-90.0, 90.0)
    check_ascending(vertical, *v_range, lines=tokens.block_lines, field="vertical angles")
    horizontal = tokens.floats(nh, "horizontal angles")
    blocks["horizontal angles"] = int(tokens.block_lines[0])
    h_range = (0.0, 360.0) if ptype == 1 else (-180.0, 180.0)
    check_ascending(horizontal, *h_range, lines=tokens.block_lines, field="horizontal angles")
    candela = tokens.floats(nv * nh, "candela values").reshape(nh, nv)
    if np.any(candela < 0):
        k = int(np.argmax(candela.ravel() < 0))
        raise PhotometryError(
            f"negative candela value {candela.ravel()[k]:g}",
            line=int(tokens.block_lines[k]),
            field=f"candela values [{k + 1}]",
        )
    if tokens.remaining:
        raise PhotometryError(
            f"{tokens.remaining} unexpected values after the candela table "
            "(do the declared angle counts match the data?)",
            line=tokens.line(),
            field="candela values",
        )
    return IesFile(
        version=version,
        keywords=keywords,
        tilt=tilt,
        n_lamps=n_lamps,
        lumens_per_lamp=lumens,
        candela_multiplier=multiplier,
        photometric_type=ptype,
        units=units,
        width=width,
        length=length,
        height=height,
        ballast_factor=ballast,
        ballast_lamp_factor=blf,
        input_watts=watts,
        vertical_deg=vertical,
        horizontal_deg=horizontal,
        candela=candela,
        lines=blocks,
    )


def _parse_tilt(tokens: Tokens) -> TiltData:
    geometry = tokens.choice("lamp-to-luminaire geometry", (1, 2, 3), "1, 2 or 3")
    line = tokens.line()
    n = check_count(tokens.int("number of tilt angles"), line=line, field="number of tilt angles")
    angles = tokens.floats(n, "tilt angles")
    check_ascending(angles, 0.0, 180.0, lines=tokens.block_lines, field="tilt angles")
    factors = tokens.floats(n, "tilt multiplying factors")
    if np.any(factors < 0):
        k = int(np.argmax(factors < 0))
        raise PhotometryError(
            "tilt factors must be ≥ 0",
            line=int(tokens.block_lines[k]),
            field=f"tilt multiplying factors [{k + 1}]",
        )
    return TiltData(geometry=geometry, angles_deg=angles, factors=factors)


def _c_symmetry(h: np.ndarray, line: int) -> str:
    """The C symmetry implied by the first and last horizontal angle (LM-63 Type C)."""
    first, last = h[0], h[-1]
    if h.size == 1:
        return "rotational"
    if first == 0 and last == 90:
        return "quadrant"
    if first == 0 and last == 180:
        return "c0_c180"
    if first == 90 and last == 270:
        return "c90_c270"
    if first == 0 and last > 180:
        return "none"
    raise PhotometryError(
        f"horizontal angles {first:g}..{last:g} match no LM-63 symmetry (0, 0..90, 0..180, 90..270, 0..360)",
        line=line,
        field="horizontal angles",
    )


def ies_distribution(f: IesFile) -> IntensityDistribution:
    """The absolute C-γ distribution of a parsed file (symmetry expanded, [cd], [m])."""
    scale = f.candela_multiplier * f.ballast_factor * f.ballast_lamp_factor
    table = f.candela * scale
    if f.photometric_type == 1:
        symmetry = _c_symmetry(f.horizontal_deg, f.lines.get("horizontal angles", 0))
        c, full = expand_c_symmetry(f.horizontal_deg, table, symmetry)
        g = f.vertical_deg
    else:
        h, rows = f.horizontal_deg, table
        if h[0] == 0 and h.size > 1:  # laterally symmetric: mirror to −H
            h = np.concatenate([-h[:0:-1], h])
            rows = np.vstack([rows[:0:-1], rows])
        c, g, full = resample_type_ab("B" if f.photometric_type == 2 else "A", h, f.vertical_deg, rows)
    to_m = FOOT_M if f.units == 1 else 1.0
    lamp = (
        f.n_lamps * f.lumens_per_lamp * f.ballast_factor * f.ballast_lamp_factor
        if f.lumens_per_lamp > 0
        else None
    )
    label = " ".join(
        v for v in (f.keywords.get("MANUFAC"), f.keywords.get("LUMCAT"), f.keywords.get("LUMINAIRE")) if v
    )
    return IntensityDistribution(
        c_angles_deg=c,
        gamma_angles_deg=g,
        table_cd=full,
        lamp_flux_lm=lamp,
        input_power_w=f.input_watts if f.input_watts > 0 else None,
        opening=_opening(f.width * to_m, f.length * to_m, f.height * to_m),
        label=label,
        tilt=f.tilt,
    )


def _opening(width_m: float, length_m: float, height_m: float) -> LuminousOpening:
    if width_m < 0 or length_m < 0:
        d_w, d_l = abs(width_m), abs(length_m)
        d_w, d_l = (d_w or d_l), (d_l or d_w)
        return LuminousOpening(length_m=d_l, width_m=d_w, height_m=abs(height_m), shape="round")
    if width_m == 0 and length_m == 0:
        return LuminousOpening(height_m=abs(height_m))
    return LuminousOpening(length_m=length_m, width_m=width_m, height_m=abs(height_m), shape="rectangular")


# ----------------------------------------------------------------------- writer


def _numbers(values, per_line: int = 10) -> list[str]:
    vals = [f"{v:.7g}" for v in np.asarray(values, dtype=float).ravel()]
    return [" ".join(vals[k : k + per_line]) for k in range(0, len(vals), per_line)]


def write_ies(dist: IntensityDistribution, *, keywords: dict[str, str] | None = None) -> str:
    """LM-63-2002 text of a distribution: Type C, metres, full 0..360 horizontal angles.

    Relative photometry (one lamp of ``lamp_flux_lm``) where the lamp flux is known, else
    absolute (−1); the candela values are the distribution's absolute intensities either
    way, so reading the text back gives the same distribution.
    """
    kw = {"TEST": "heliodon export", "LUMINAIRE": dist.label or "unnamed"}
    kw.update(keywords or {})
    out = ["IESNA:LM-63-2002"]
    out += [f"[{k.upper()}] {' '.join(str(v).split())}" for k, v in kw.items()]
    out.append("TILT=NONE")
    o = dist.opening
    sign = -1.0 if o.shape == "round" else 1.0
    lumens = dist.lamp_flux_lm if dist.lamp_flux_lm else -1.0
    nv, nh = dist.gamma_angles_deg.size, dist.c_angles_deg.size
    out.append(
        f"1 {lumens:.7g} 1 {nv} {nh} 1 2 {sign * o.width_m:.6g} {sign * o.length_m:.6g} {o.height_m:.6g}"
    )
    out.append(f"1 1 {dist.input_power_w or 0:.6g}")
    out += _numbers(dist.gamma_angles_deg)
    out += _numbers(dist.c_angles_deg)
    for row in dist.table_cd:
        out += _numbers(row)
    return "\n".join(out) + "\n"
