"""Writes the analytic photometric test files in this folder (run from the repository root:
python tests/data/photometry/generate.py). The files are committed; this script documents
exactly what they contain. Every distribution is a closed form, so its flux is known:

- isotropic_c_2002.ies   I = 100 cd everywhere                     Φ = 4π·100 lm
- lambertian_c_1986.ies  I = I₀ cos γ, I₀ = 1000/π cd (no header,   Φ = π I₀ = 1000 lm
                         feet, quadrant symmetry, multiplier 0.5)
- cos4_c_1995.ies        I = 500 cos⁴ γ (bilateral 0..180)         Φ = 2π·500/5 lm
- lambertian_isym1.ldt   I = (1000/π) cos γ cd/klm, 2000 lm lamps  Φ = 2000 lm
- asym_c_2019.ies and asym_isym0.ldt: the same asymmetric distribution
                         I = 300 cos γ (1 + 0.5 cos C + 0.3 sin C)  Φ = 300 π lm
- lambertian_b.ies       Type B, I = 400 cos V cos H (= 400 cos γ)  Φ = 400 π lm
- lambertian_a.ies       Type A, I = 400 max(0, −sin V) (= 400 cos γ), lateral symmetry
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def nums(values, per_line=10):
    v = [f"{x:.6f}".rstrip("0").rstrip(".") if x else "0" for x in np.ravel(values)]
    return "\n".join(" ".join(v[k : k + per_line]) for k in range(0, len(v), per_line))


def cosd(a):
    return np.cos(np.radians(a))


def sind(a):
    return np.sin(np.radians(a))


def write(name, text):
    with open(HERE / name, "w", encoding="utf-8", newline="") as f:
        f.write(text)


def ies(header, keywords, line1, line2, v, h, cd, tilt="TILT=NONE"):
    parts = [header] if header else []
    parts += [*keywords, tilt, line1, line2, nums(v), nums(h), nums(cd)]
    return "\r\n".join(parts) + "\r\n"


def ldt(isym, mc, dc, ng, dg, name, flux, watts, c, g, values, lum=(0, 0)):
    lines = [
        "Heliodon test data",
        "1" if isym == 1 else "0",
        str(isym),
        str(mc),
        f"{dc:g}",
        str(ng),
        f"{dg:g}",
        "report 1",
        name,
        "NR-1",
        name + ".ldt",
        "2026",
        "100",
        "100",
        "50",
        f"{lum[0]:g}",
        f"{lum[1]:g}",
        "0",
        "0",
        "0",
        "0",
        "100",
        "100",
        "1",
        "0",
        "1",
        "1",
        "LED",
        f"{flux:g}",
        "4000",
        "80",
        f"{watts:g}",
    ]
    lines += ["0"] * 10
    lines += [f"{x:g}" for x in c] + [f"{x:g}" for x in g]
    lines += [f"{x:.6f}" for x in np.ravel(values)]
    return "\r\n".join(lines) + "\r\n"


def main():
    g180 = np.arange(0, 181, 10.0)
    write(
        "isotropic_c_2002.ies",
        ies(
            "IESNA:LM-63-2002",
            ["[TEST] isotropic 100 cd", "[MANUFAC] Heliodon tests"],
            "1 -1 1 19 1 1 2 0 0 0",
            "1 1 10",
            g180,
            [0],
            np.full(19, 100.0),
        ),
    )

    g90 = np.arange(0, 90.1, 2.5)
    i0 = 1000 / np.pi
    h = np.array([0, 45, 90.0])
    cd = np.tile(2 * i0 * cosd(g90), (3, 1))  # stored ×2, candela multiplier 0.5
    write(
        "lambertian_c_1986.ies",
        ies(
            "",
            ["Lambertian test luminaire, 1986 layout", "no header line"],
            "1 1000 0.5 37 3 1 1 -1 -1 0",
            "1 1 12",
            g90,
            h,
            cd,
        ),
    )

    h = np.arange(0, 181, 45.0)
    cd = np.tile(500 * cosd(g90) ** 4, (5, 1))
    write(
        "cos4_c_1995.ies",
        ies(
            "IESNA:LM-63-1995",
            ["[TEST] cos^4", "[MORE] second line"],
            "1 -1 1 37 5 1 2 0.6 1.2 0",
            "1 1 0",
            g90,
            h,
            cd,
        ),
    )

    g5 = np.arange(0, 181, 5.0)
    c15 = np.arange(0, 360, 15.0)
    write(
        "lambertian_isym1.ldt",
        ldt(1, 24, 15, 37, 5, "lambertian", 2000, 20, c15, g5, i0 * np.clip(cosd(g5), 0, None), lum=(200, 0)),
    )

    g = np.arange(0, 90.1, 5.0)
    c = np.arange(0, 361, 15.0)
    table = 300 * cosd(g)[None, :] * (1 + 0.5 * cosd(c) + 0.3 * sind(c))[:, None]
    write(
        "asym_c_2019.ies",
        ies(
            "IES:LM-63-2019",
            ["[TEST] asymmetric", "[ISSUEDATE] 2026-01-01", "[MANUFAC] Heliodon"],
            "1 3000 1 19 25 1 2 0.3 0.6 0",
            "1 1.00001 30",
            g,
            c,
            table,
        ),
    )
    write(
        "asym_isym0.ldt",
        ldt(0, 24, 15, 19, 5, "asymmetric", 3000, 30, c[:-1], g, table[:-1] * 1000 / 3000, lum=(600, 300)),
    )

    hb = np.arange(-90, 90.1, 5.0)
    vb = np.arange(-90, 90.1, 5.0)
    cd = 400 * cosd(vb)[None, :] * cosd(hb)[:, None]
    write(
        "lambertian_b.ies",
        ies(
            "IESNA:LM-63-2002",
            ["[TEST] type B lambertian"],
            f"1 -1 1 {vb.size} {hb.size} 2 2 0 0 0",
            "1 1 0",
            vb,
            hb,
            cd,
        ),
    )

    ha = np.arange(0, 180.1, 5.0)
    cd = np.tile(400 * np.clip(-sind(vb), 0, None), (ha.size, 1))
    write(
        "lambertian_a.ies",
        ies(
            "IESNA:LM-63-2002",
            ["[TEST] type A lambertian"],
            f"1 -1 1 {vb.size} {ha.size} 3 2 0 0 0",
            "1 1 0",
            vb,
            ha,
            cd,
        ),
    )


if __name__ == "__main__":
    main()
