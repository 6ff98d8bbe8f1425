"""Small text builders for photometric test files (IES LM-63-2002 and EULUMDAT)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

DATA = Path(__file__).parents[2] / "data" / "photometry"


def read_text(name: str) -> str:
    """A test file from tests/data/photometry, line ends untouched."""
    with open(DATA / name, encoding="utf-8", newline="") as f:
        return f.read()


def cosd(a):
    return np.cos(np.radians(a))


def sind(a):
    return np.sin(np.radians(a))


def ies_text(
    v,
    h,
    cd,
    *,
    lumens=-1.0,
    multiplier=1.0,
    ptype=1,
    units=2,
    dims=(0, 0, 0),
    ballast=1.0,
    second=1.0,
    watts=0.0,
    header="IESNA:LM-63-2002",
    tilt="TILT=NONE",
) -> str:
    """LM-63 text; ``cd`` (nh, nv)."""
    lines = [header] if header else []
    lines += ["[TEST] builder", tilt]
    lines.append(
        f"1 {lumens:g} {multiplier:g} {len(v)} {len(h)} {ptype} {units} " + " ".join(f"{d:g}" for d in dims)
    )
    lines.append(f"{ballast:g} {second:g} {watts:g}")
    lines.append(" ".join(f"{x:g}" for x in v))
    lines.append(" ".join(f"{x:g}" for x in h))
    for row in np.atleast_2d(cd):
        lines.append(" ".join(f"{x:.9g}" for x in row))
    return "\n".join(lines) + "\n"


def ldt_text(
    isym,
    c,
    g,
    values_cd_klm,
    *,
    flux_lm=1000.0,
    watts=10.0,
    n_lamps=1,
    conversion=1.0,
    lum_mm=(0, 0),
) -> str:
    """EULUMDAT text; ``c`` all Mc angles, ``values_cd_klm`` (stored planes, ng)."""
    lines = [
        "builder",
        "0",
        str(isym),
        str(len(c)),
        "0",
        str(len(g)),
        "0",
        "",
        "lum",
        "",
        "",
        "",
        "100",
        "100",
        "50",
        f"{lum_mm[0]:g}",
        f"{lum_mm[1]:g}",
        "0",
        "0",
        "0",
        "0",
        "100",
        "100",
        f"{conversion:g}",
        "0",
        "1",
        str(n_lamps),
        "LED",
        f"{flux_lm:g}",
        "3000",
        "80",
        f"{watts:g}",
    ]
    lines += ["0"] * 10
    lines += [f"{x:g}" for x in c] + [f"{x:g}" for x in g]
    lines += [f"{x:.9g}" for x in np.ravel(values_cd_klm)]
    return "\n".join(lines) + "\n"
