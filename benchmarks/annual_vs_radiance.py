"""Heliodon's annual run against Radiance's annual methods (through pyradiance's binaries):
the sidelit office for a full year of the Chicago weather, in one run (prints the tables).

    python benchmarks/annual_vs_radiance.py [--quick] [--repeats 3] [--clear-hours 4]
                                            [--weather EPW] [--work DIR] [--report-only]

See benchmarks/README.md ("annual_vs_radiance.py") for the tables. The Radiance side:

- **Two-phase** (DC): ``epw2wea`` → ``gendaymtx -m MF -c 1 1 1 -O0`` (the Perez sky of each
  hour with the sun smeared over the patches around it) → ``rfluxmtx`` sensors × (ground +
  Reinhart MF sky bins) → ``dctimestep`` → hourly illuminance, at MF 1 and MF 4.
- **Exact sun** (the direct-sun replacement of the five-phase method, as Ladybug Tools'
  annual recipe does it): E = DC·S − DC_d·S_sun + C_sun·E_dn. DC_d is ``rfluxmtx -ab 1`` of
  the black room (only the light that reaches a sensor straight through the glazing),
  S_sun = S − S_sky the sun part of the sky matrix (``gendaymtx -s`` is the sky alone; the
  ground rows agree, so the sun's light on the ground stays in DC·S), C_sun ``rcontrib
  -ab 0`` of one solar disc per sunlit hour at its true (SPA, mid-hour) position, E_dn the
  hour's direct-normal illuminance of Radiance's own Perez conversion (the sun part's
  Σ L Ω over the MF 1 patches). So the sun's direct light is exact; its interreflected part
  stays the patch sun's.
- **Per-hour reference**: ``gendaylit -W DNI DHI`` (Perez sky + sun of that hour) and
  ``rtrace -I`` without the ambient cache.

The Heliodon side is ``engine.annual.run.simulate_annual``, cold and warm, each run in a
fresh process. Both sides' metrics come from the same engine.annual.metrics functions.

Illuminance [lx] = 179 · (0.265 R + 0.670 G + 0.065 B) (Radiance's white efficacy, as
``vs_radiance.py``); ``-c 1 1 1`` keeps the sky grey, so the three channels agree. The
script is deterministic in its choices (sensors, hours, settings, seeds); Radiance's
``-n 2`` splits its random walks over two processes, so its last digits vary run to run.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from vs_radiance import RADIANCE_EFFICACY_LM_W, scene_rad
from vs_radiance import RGB_TO_Y as _RGB_TO_Y

RGB_TO_Y = np.asarray(_RGB_TO_Y)
GNU_TIME = Path("/usr/bin/time")
"""GNU time, for each Radiance program's peak resident set (Debian package ``time``)."""
SUN_ANGLE_DEG = 0.533
"""Radiance's solar disc (gendaylit, gensky): full apex angle [deg]."""


def sun_solid_angle_sr(angle_deg: float = SUN_ANGLE_DEG) -> float:
    """Solid angle [sr] of a disc of full apex angle ``angle_deg``: 2π (1 − cos(θ/2))."""
    return 2 * np.pi * (1 - np.cos(np.radians(angle_deg) / 2))


@dataclass(frozen=True)
class RadianceParams:
    """Ambient settings of each Radiance stage (argument tuples)."""

    dc: tuple[str, ...]  # rfluxmtx of the room (the two-phase DC)
    direct: tuple[str, ...]  # rfluxmtx of the black room, -ab 1 (DC_d)
    sun: tuple[str, ...]  # rcontrib of the suns, -ab 0
    rtrace: tuple[str, ...]  # single clear hours


def _lw(ad: int) -> str:
    return f"{1.0 / ad:.3g}"


def params(ad_dc: int, ad_rtrace: int, ab: int = 8) -> RadianceParams:
    """Settings with -ad as given and -lw = 1/-ad (Russian roulette below one first-bounce ray)."""
    return RadianceParams(
        dc=("-ab", str(ab), "-ad", str(ad_dc), "-lw", _lw(ad_dc)),
        direct=("-ab", "1", "-ad", str(ad_dc), "-lw", _lw(ad_dc)),
        sun=("-ab", "0", "-dc", "1", "-dt", "0", "-dj", "0", "-st", "0", "-ss", "0", "-lw", "1e-9"),
        rtrace=("-ab", str(ab), "-ad", str(ad_rtrace), "-aa", "0", "-lw", _lw(ad_rtrace)),
    )


class Radiance:
    """Runs Radiance programs from pyradiance's bin directory in ``work``; records each stage's
    wall time [s]."""

    def __init__(self, work: Path, nproc: int = 2):
        import pyradiance  # noqa: F401  (sets RAYPATH for the bundled library)
        from pyradiance.anci import BINPATH

        self.bin = Path(BINPATH)
        self.work = work
        self.nproc = nproc
        lib = self.bin.parent / "lib"
        self.env = {
            **os.environ,
            "PATH": f"{self.bin}{os.pathsep}{os.environ.get('PATH', '')}",  # rfluxmtx calls rcontrib
            "RAYPATH": f".{os.pathsep}{lib}",
        }
        self.times_s: dict[str, float] = {}
        self.rss_mib: dict[str, float] = {}

    def run(self, stage: str, args: list[str], stdin: Path | None = None, stdout: Path | None = None):
        """Run one program; time it under ``stage`` (times add up) and keep the stage's peak
        resident set; returns stdout text when not written to a file.

        The peak comes from GNU time (``/usr/bin/time -f %M``: the program and the children
        it waited for, rcontrib under rfluxmtx). Not from this process's wait4: Linux carries
        a parent's high-water mark into a child's ru_maxrss across fork and exec, so every
        program started from a large Python process would report at least its size."""
        cmd = [str(self.bin / args[0]), *args[1:]]
        mem = self.work / ".peak_rss_kib"
        if GNU_TIME.is_file():
            cmd = [str(GNU_TIME), "-f", "%M", "-o", str(mem), *cmd]
        t = time.perf_counter()
        fin = open(stdin, "rb") if stdin is not None else subprocess.DEVNULL
        fout = open(stdout, "wb") if stdout is not None else subprocess.PIPE
        try:
            res = subprocess.run(
                cmd, stdin=fin, stdout=fout, stderr=subprocess.PIPE, cwd=self.work, env=self.env
            )
        finally:
            for f in (fin, fout):
                if f not in (subprocess.DEVNULL, subprocess.PIPE):
                    f.close()
        self.times_s[stage] = self.times_s.get(stage, 0.0) + time.perf_counter() - t
        if res.returncode != 0:
            raise RuntimeError(f"{' '.join(args)}: exit {res.returncode}: {res.stderr.decode()[-2000:]}")
        if GNU_TIME.is_file():
            kib = float(mem.read_text().split()[-1])
            self.rss_mib[stage] = max(self.rss_mib.get(stage, 0.0), kib / 1024)
        return None if stdout is not None else res.stdout.decode()


# -------------------------------------------------------------------- matrix files


def read_matrix(path: Path) -> np.ndarray:
    """A Radiance matrix file with a header (float or double binary) as (rows, cols, comps)."""
    raw = path.read_bytes()
    end = raw.index(b"\n\n")
    header = dict(
        line.split("=", 1) for line in raw[:end].decode(errors="replace").splitlines() if "=" in line
    )
    rows, cols = int(header["NROWS"]), int(header["NCOLS"])
    comps = int(header.get("NCOMP", "3"))
    fmt = header["FORMAT"].strip()
    dtype = {"float": "<f4", "double": "<f8"}[fmt]
    if header.get("BigEndian", "0").strip() == "1":
        dtype = dtype.replace("<", ">")
    return np.frombuffer(raw[end + 2 :], dtype=dtype).reshape(rows, cols, comps)


def luminous(rgb: np.ndarray) -> np.ndarray:
    """Radiance RGB radiometric values (..., 3) → photometric (...) (× 179 lm/W, Y weights)."""
    return RADIANCE_EFFICACY_LM_W * (np.asarray(rgb, dtype=float) @ RGB_TO_Y)


def write_sensors(path: Path, points_m: np.ndarray, normals: np.ndarray) -> None:
    """One ``x y z nx ny nz`` line per sensor, for rtrace/rfluxmtx -I."""
    lines = (" ".join(f"{c:.6f}" for c in (*p, *n)) for p, n in zip(points_m, normals, strict=True))
    path.write_text("\n".join(lines) + "\n")


def sky_receiver_rad(mf: int) -> str:
    """rfluxmtx receiver: the ground as one bin (h=u), then the sky in Reinhart MF bins (h=rMF),
    +Y north, the order gendaymtx's rows have."""
    return (
        "#@rfluxmtx h=u u=Y\nvoid glow ground_glow\n0\n0\n4 1 1 1 0\n\n"
        "ground_glow source ground\n0\n0\n4 0 0 -1 180\n\n"
        f"#@rfluxmtx h=r{mf} u=Y\nvoid glow sky_glow\n0\n0\n4 1 1 1 0\n\n"
        "sky_glow source sky\n0\n0\n4 0 0 1 180\n"
    )


def suns_rad(directions: np.ndarray) -> tuple[str, list[str]]:
    """One solar disc per direction (m, 3), each its own ``light`` modifier of radiance 1/Ω_sun
    (so a disc gives 1 W/m² on a plane facing it), and the modifier names."""
    radiance = 1.0 / sun_solid_angle_sr()
    names, text = [], []
    for k, d in enumerate(directions):
        names.append(f"sol{k}")
        text.append(
            f"void light sol{k}\n0\n0\n3 {radiance:.6g} {radiance:.6g} {radiance:.6g}\n"
            f"sol{k} source sun{k}\n0\n0\n4 {d[0]:.8f} {d[1]:.8f} {d[2]:.8f} {SUN_ANGLE_DEG}\n"
        )
    return "".join(text), names


def glow_sky_rad() -> str:
    """The sky and ground hemispheres for gendaylit's ``skyfunc`` (perezlum.cal gives both)."""
    return (
        "skyfunc glow sky_glow\n0\n0\n4 1 1 1 0\n"
        "sky_glow source sky\n0\n0\n4 0 0 1 180\n"
        "skyfunc glow ground_glow\n0\n0\n4 1 1 1 0\n"
        "ground_glow source ground\n0\n0\n4 0 0 -1 180\n"
    )


# --------------------------------------------------------------------- the stages


def make_wea(rad: Radiance, epw: Path) -> Path:
    """epw2wea: the EPW as Radiance's weather tape (records at the mid-hour)."""
    wea = rad.work / "weather.wea"
    rad.run("epw2wea", ["epw2wea", str(epw), str(wea)])
    return wea


def sky_matrices(rad: Radiance, wea: Path, mf: int, ground_reflectance: float) -> tuple[Path, Path]:
    """gendaymtx: the full sky matrix and the sky-only one (``-s``, no sun), binary float, MF ``mf``."""
    full, sky = rad.work / f"sky_mf{mf}.smx", rad.work / f"skyonly_mf{mf}.smx"
    g = f"{ground_reflectance}"
    common = ["-m", str(mf), "-c", "1", "1", "1", "-g", g, g, g, "-O0", "-of"]
    rad.run(f"gendaymtx MF{mf}", ["gendaymtx", *common, str(wea)], stdout=full)
    rad.run(f"gendaymtx -s MF{mf}", ["gendaymtx", "-s", *common, str(wea)], stdout=sky)
    return full, sky


def daylight_coefficients(
    rad: Radiance, octree: Path, sensors: Path, n: int, mf: int, args: tuple, stage: str, name: str
) -> Path:
    """rfluxmtx sensors × (ground + sky bins): binary float, ground first."""
    receiver = rad.work / f"sky_r{mf}.rad"
    receiver.write_text(sky_receiver_rad(mf))
    out = rad.work / f"{name}_mf{mf}.mtx"
    cmd = ["rfluxmtx", "-I+", "-y", str(n), *args, "-n", str(rad.nproc), "-faf", "-", receiver.name]
    rad.run(stage, [*cmd, "-i", octree.name], stdin=sensors, stdout=out)
    return out


def sun_coefficients(
    rad: Radiance, scene_text: str, sensors: Path, n: int, dirs: np.ndarray, args
) -> np.ndarray:
    """rcontrib -ab 0 of one unit solar disc per direction: (n, m) direct irradiance per unit
    normal irradiance [-] (the sun's direct light through the glazing, shadowed)."""
    text, names = suns_rad(dirs)
    (rad.work / "suns.rad").write_text(text)
    (rad.work / "suns.mod").write_text("\n".join(names) + "\n")
    (rad.work / "scene_suns.rad").write_text(scene_text)
    octree = rad.work / "suns.oct"
    rad.run("rcontrib suns", ["oconv", "scene_suns.rad", "suns.rad"], stdout=octree)
    out = rad.work / "suns.mtx"
    cmd = ["rcontrib", "-I+", "-y", str(n), *args, "-n", str(rad.nproc), "-faf", "-h"]
    # -h drops the header: rcontrib's float output is then n rows × m modifiers × 3
    rad.run("rcontrib suns", [*cmd, "-M", "suns.mod", octree.name], stdin=sensors, stdout=out)
    raw = np.fromfile(out, dtype="<f4")
    return (raw.reshape(n, len(names), 3) @ RGB_TO_Y).astype(float)


def dctimestep_lx(rad: Radiance, dc: Path, sky: Path, mf: int) -> np.ndarray:
    """dctimestep DC × sky matrix → (h, n) [lx]."""
    out = rad.work / f"ill_mf{mf}.mtx"
    rad.run(f"dctimestep MF{mf}", ["dctimestep", "-of", dc.name, sky.name], stdout=out)
    return luminous(read_matrix(out)).T


def patch_sun_lx(dc_d: np.ndarray, s_full: np.ndarray, s_sky: np.ndarray) -> np.ndarray:
    """(h, n) the patch sun's direct light [lx]: DC_d (n, p, 3) · (S_full − S_sky) (p, h, 3),
    one matrix product per channel (sky rows only)."""
    out = np.zeros((s_full.shape[1], dc_d.shape[0]))
    for c in range(3):
        sun_c = s_full[:, :, c].astype(float) - s_sky[:, :, c]
        out += RADIANCE_EFFICACY_LM_W * RGB_TO_Y[c] * (dc_d[:, :, c].astype(float) @ sun_c).T
    return out


def direct_normal_lx(s_full: np.ndarray, s_sky: np.ndarray, solid_angles_sr: np.ndarray) -> np.ndarray:
    """(h,) direct-normal illuminance [lx] of the MF 1 sun (S_full − S_sky, sky rows (145, h, 3)):
    Σ_patches L Ω (gendaymtx spreads the sun's radiance over the patches nearest to it
    keeping its normal irradiance)."""
    sun = s_full.astype(float) - s_sky
    return luminous(np.einsum("phc,p->hc", sun, solid_angles_sr))


def clear_hour_sky(
    rad: Radiance, month: int, day: int, hour: float, site, dni: float, dhi: float, rho_g: float
):
    """gendaylit Perez sky + sun of one hour (irradiances [W/m²]), with the glow hemispheres."""
    text = rad.run(
        "rtrace clear hours",
        [
            "gendaylit",
            str(month),
            str(day),
            f"{hour:.3f}",
            "-a",
            f"{site['latitude']}",
            "-o",
            f"{site['longitude']}",
            "-m",
            f"{site['meridian']}",
            "-g",
            f"{rho_g}",
            "-W",
            f"{dni}",
            f"{dhi}",
        ],
    )
    return text + glow_sky_rad()


def rtrace_lx(rad: Radiance, octree: Path, sensors: Path, args: tuple) -> np.ndarray:
    """rtrace -I illuminance [lx] (n,) at the sensors."""
    text = rad.run(
        "rtrace clear hours",
        ["rtrace", "-h", "-I+", "-w", "-n", str(rad.nproc), *args, octree.name],
        stdin=sensors,
    )
    rgb = np.array([[float(x) for x in line.split()[:3]] for line in text.splitlines() if line.strip()])
    return luminous(rgb)


# ------------------------------------------------------------------ the comparison

CHICAGO_EPW = "USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw"
TIME_ZONE = "America/Chicago"
REFERENCE = params(ad_dc=65536, ad_rtrace=16384)
CHECK = params(ad_dc=16384, ad_rtrace=4096)
QUICK = params(ad_dc=1024, ad_rtrace=512, ab=5)
REFERENCE_COLUMN = "Radiance exact sun MF1"
"""The column Heliodon is held to: at MF 1 each sky bin gets about 450 of the reference's
65,536 first-bounce rays, so the patch sun subtracted (DC_d·S_sun) is far less noisy than
at MF 4's 2305 bins (about 28 each)."""
CLEAR_SEASONS = ((12, 1, 2), (3, 4, 5), (6, 7, 8), (9, 10, 11))


BUSY_LOAD_PER_CORE = 2.0
"""Above this load average per usable core (before or after the run) the speed target is
not judged: Radiance's stages and Heliodon's runs follow each other, so they meet
different loads and their ratio measures the machine as much as the programs."""


def default_epw() -> Path:
    """The Chicago TMY3 EPW beside the repository (../shared/data/weather/)."""
    root = Path(__file__).resolve().parents[1]
    for base in (root.parent / "shared", root.parents[1] / "shared"):
        p = base / "data" / "weather" / CHICAGO_EPW
        if p.is_file():
            return p
    raise SystemExit(f"no {CHICAGO_EPW}: give --weather")


def annual_doc(mf: int, quality: str = "standard") -> dict:
    """examples/sidelit_office.json with an annual block: LM-83 occupancy on Chicago's local
    clock, Reinhart MF ``mf``, ground ρ 0.2, no shade groups."""
    root = Path(__file__).resolve().parents[1]
    doc = json.loads((root / "examples" / "sidelit_office.json").read_text())
    doc["settings"]["quality"] = quality
    doc["annual"] = {"time_zone": TIME_ZONE, "sky_subdivision": mf, "ground_reflectance": 0.2}
    return doc


def wea_records(wea: Path) -> tuple[dict, np.ndarray]:
    """epw2wea's site ({latitude, longitude west +, meridian west +}) and (h, 5) records
    (month, day, hour [h, mid-hour], DNI, DHI [W/m²])."""
    lines = wea.read_text().splitlines()
    head = dict(line.split(None, 1) for line in lines[:6])
    site = {
        "latitude": float(head["latitude"]),
        "longitude": float(head["longitude"]),
        "meridian": float(head["time_zone"]),
    }
    return site, np.loadtxt(lines[6:], ndmin=2)


def pick_clear_hours(weather, sun, occupied: np.ndarray, count: int) -> list[int]:
    """Deterministic clear, sunlit, occupied records, one per season (the highest direct-normal
    irradiance with the sun in front of the south window: azimuth 100–260°, altitude ≥ 10°,
    diffuse ≤ 200 W/m²)."""
    dni = weather.direct_normal_irradiance_w_m2
    dhi = weather.diffuse_horizontal_irradiance_w_m2
    month = (weather.hour_end_local_standard - np.timedelta64(30, "m")).astype("datetime64[M]")
    month = month.astype(int) % 12 + 1
    ok = (
        occupied & (sun.altitude_deg >= 10) & (sun.azimuth_deg > 100) & (sun.azimuth_deg < 260) & (dhi <= 200)
    )
    picked = []
    for season in CLEAR_SEASONS[:count]:
        cand = np.flatnonzero(ok & np.isin(month, season))
        if len(cand):
            picked.append(int(cand[np.argmax(dni[cand])]))
    return picked


def metrics_of(e_occ_lx: np.ndarray, direct_occ_lx: np.ndarray, areas_m2) -> dict:
    """sDA300/50 %, ASE1000,250, area-mean DA300 and UDI bins [%] of (h_occ, n) illuminance and
    direct sun [lx], by engine.annual.metrics (the same functions for both programs)."""
    from engine.annual.metrics.area import area_mean
    from engine.annual.metrics.da import daylight_autonomy_pct
    from engine.annual.metrics.lm83 import annual_sunlight_exposure, spatial_daylight_autonomy
    from engine.annual.metrics.udi import useful_daylight_illuminance

    u = useful_daylight_illuminance(e_occ_lx)
    out = {
        "sDA300/50% [%]": spatial_daylight_autonomy(e_occ_lx, areas_m2).percent,
        "ASE1000,250 [%]": annual_sunlight_exposure(direct_occ_lx, areas_m2).percent,
        "mean DA300 [%]": area_mean(daylight_autonomy_pct(e_occ_lx, 300.0), areas_m2),
        "UDI <100 [%]": area_mean(u.fell_short_pct, areas_m2),
        "UDI 100-300 [%]": area_mean(u.supplementary_pct, areas_m2),
        "UDI 300-3000 [%]": area_mean(u.autonomous_pct, areas_m2),
        "UDI >3000 [%]": area_mean(u.exceeded_pct, areas_m2),
    }
    return {k: float(v) for k, v in out.items()}


def hour_errors(values_lx: np.ndarray, ref_lx: np.ndarray) -> dict:
    """Per-sensor difference from the rtrace reference at one hour: rms and mean of the
    relative difference [%] and rms [lx]."""
    rel = values_lx / np.maximum(ref_lx, 1e-9) - 1
    return {
        "rms_pct": float(100 * np.sqrt(np.mean(rel**2))),
        "mean_pct": float(100 * (values_lx.mean() / ref_lx.mean() - 1)),
        "rms_lx": float(np.sqrt(np.mean((values_lx - ref_lx) ** 2))),
    }


def radiance_side(args, p: RadianceParams, work: Path, mfs, clear: list[int], label: str) -> dict:
    """Every Radiance stage (module docstring) for the sidelit office and the weather;
    returns stage times [s], hourly arrays [lx] and the clear hours' rtrace illuminance."""

    from engine.annual.weather import read_weather, sun_positions
    from engine.scene import load_scene
    from engine.sensors import sensor_layouts
    from engine.sky.subdivision import tregenza_patches

    work.mkdir(parents=True, exist_ok=True)
    rad = Radiance(work, args.nproc)
    doc = annual_doc(1)
    layouts = sensor_layouts(load_scene(doc))
    points = np.vstack([lay.points_m for lay in layouts])
    normals = np.vstack([lay.normals for lay in layouts])
    n = len(points)
    sensors = work / "sensors.pts"
    write_sensors(sensors, points, normals)
    weather = read_weather(args.weather)
    sun = sun_positions(weather)

    t = time.perf_counter()
    (work / "scene.rad").write_text(scene_rad(doc))
    (work / "black.rad").write_text(scene_rad(doc, black=True))
    rad.run("oconv", ["oconv", "scene.rad"], stdout=work / "scene.oct")
    rad.run("oconv black", ["oconv", "black.rad"], stdout=work / "black.oct")
    wea = make_wea(rad, args.weather)
    out: dict = {"label": label, "params": {k: " ".join(v) for k, v in p.__dict__.items()}, "mf": {}}
    for mf in mfs:
        full, sky = sky_matrices(rad, wea, mf, 0.2)
        dc = daylight_coefficients(rad, work / "scene.oct", sensors, n, mf, p.dc, f"rfluxmtx MF{mf}", "dc")
        total = dctimestep_lx(rad, dc, full, mf)
        t0 = time.perf_counter()
        dcd = daylight_coefficients(
            rad, work / "black.oct", sensors, n, mf, p.direct, f"rfluxmtx black MF{mf}", "dcd"
        )
        dc_d = read_matrix(dcd)[:, 1:]  # sky bins only: the sun's light on the ground stays in DC·S
        s_full, s_sky = read_matrix(full)[1:], read_matrix(sky)[1:]
        direct_patch = patch_sun_lx(dc_d, s_full, s_sky)
        if mf == 1:
            e_dn = direct_normal_lx(s_full, s_sky, tregenza_patches()[1])
        del s_full, s_sky
        rad.times_s[f"compose MF{mf}"] = time.perf_counter() - t0
        out["mf"][mf] = {
            "total_lx": total,
            "direct_patch_sun_lx": direct_patch,
        }
    # exact sun: one disc per record with Radiance's direct-normal illuminance
    lit = np.flatnonzero(sun.up & (e_dn > 0))
    c_sun = sun_coefficients(
        rad, scene_rad(doc), sensors, n, sun.directions(doc.get("north_deg", 0.0))[lit], p.sun
    )
    direct_exact = np.zeros((weather.n_hours, n))
    direct_exact[lit] = (c_sun / sun_solid_angle_sr()).T * e_dn[lit, None]
    out["direct_normal_lx"] = e_dn
    out["direct_exact_lx"] = direct_exact
    for mf in mfs:
        m = out["mf"][mf]
        t0 = time.perf_counter()
        exact = m["total_lx"] - m["direct_patch_sun_lx"] + direct_exact
        m["negative_clipped"] = int(np.sum(exact < 0))  # noise of DC against DC_d
        m["exact_sun_lx"] = np.maximum(exact, 0.0)
        rad.times_s[f"compose MF{mf}"] += time.perf_counter() - t0
    out["pipeline_s"] = time.perf_counter() - t

    # single clear hours: gendaylit + rtrace
    site, recs = wea_records(wea)
    out["clear"] = {}
    for k in clear:
        month, day, hour, dni, dhi = recs[k]
        sky_text = clear_hour_sky(rad, int(month), int(day), hour, site, dni, dhi, 0.2)
        (work / f"clear_{k}.rad").write_text(sky_text)
        rad.run(
            "rtrace clear hours", ["oconv", "scene.rad", f"clear_{k}.rad"], stdout=work / f"clear_{k}.oct"
        )
        t0 = time.perf_counter()
        e = rtrace_lx(rad, work / f"clear_{k}.oct", sensors, p.rtrace)
        out["clear"][k] = {"rtrace_lx": e, "seconds": time.perf_counter() - t0, "dni": dni, "dhi": dhi}
    out["times_s"] = dict(rad.times_s)
    out["rss_mib"] = dict(rad.rss_mib)
    out["n"] = n
    return out


def radiance_stages(mf: int, exact: bool) -> list[str]:
    """The stages of one Radiance run: two-phase; with ``exact`` also the black DC, the suns
    and the composition."""
    keys = ["oconv", "epw2wea", f"gendaymtx MF{mf}", f"rfluxmtx MF{mf}", f"dctimestep MF{mf}"]
    if exact:
        keys += ["oconv black", f"gendaymtx -s MF{mf}", f"rfluxmtx black MF{mf}", "rcontrib suns"]
        keys.append(f"compose MF{mf}")
    return keys


def radiance_end_to_end_s(times: dict, mf: int, exact: bool) -> float:
    """A Radiance run's wall time [s]: the sum of its stages."""
    return sum(times.get(k, 0.0) for k in radiance_stages(mf, exact))


def radiance_peak_rss_mib(rss: dict, mf: int, exact: bool) -> float:
    """A Radiance run's peak memory [MiB]: its largest process (the stages run one by one)."""
    return max(rss.get(k, 0.0) for k in radiance_stages(mf, exact))


# ------------------------------------------------------------------- Heliodon side


def heliodon_child(mf: int, quality: str, epw: str, cache_dir: str, clear: list[int]) -> dict:
    """One ``simulate_annual`` in this (fresh) process: wall time [s] of the call, of each
    progress stage, ru_maxrss [MiB], and the first sensor set's occupied illuminance and
    direct sun [lx] (shades operated / open; the office has no shade groups)."""
    from engine.annual.run import simulate_annual
    from engine.annual.weather import read_weather
    from engine.scene import load_scene

    scene = load_scene(annual_doc(mf, quality))
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    marks: list[tuple[str, float]] = []

    def progress(stage: str, fraction: float) -> None:
        if not marks or marks[-1][0] != stage:
            marks.append((stage, time.perf_counter()))

    t = time.perf_counter()
    weather = read_weather(epw)
    t_weather = time.perf_counter() - t
    t = time.perf_counter()
    res = simulate_annual(scene, weather, progress=progress, cache_dir=cache_dir)
    seconds = time.perf_counter() - t
    end = time.perf_counter()
    stages: dict[str, float] = {}
    for (name, t0), (_, t1) in zip(marks, [*marks[1:], ("end", end)], strict=True):
        stages[name] = stages.get(name, 0.0) + t1 - t0
    first = res.sets[0]
    occupied = res.occupancy.mask
    row = np.cumsum(occupied) - 1
    return {
        "seconds": seconds,
        "weather_s": t_weather,
        "stages_s": stages,
        "timings_s": dict(res.timings_s),
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rss_before_mib": rss_before,
        "set": first.name,
        "illuminance_lx": np.asarray(first.illuminance_lx, dtype=np.float32),
        "direct_sun_lx": np.asarray(first.direct_sun_lx, dtype=np.float32),
        "clear_lx": {k: np.asarray(first.illuminance_lx[row[k]]) for k in clear if occupied[k]},
        "own_metrics": {
            "sDA300/50% [%]": float(first.metrics.sda.percent),
            "ASE1000,250 [%]": float(first.metrics.ase.percent),
        },
        "occupied": occupied,
        "sun_hours": int(res.sun_hours),
        "patches": int(res.patches),
    }


def in_child(fn, *args):
    """Run fn(*args) in a fresh spawned process (its own peak memory, no warm caches in memory)."""
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(fn, args)


def heliodon_side(args, mf: int, quality: str, repeats: int, clear: list[int]) -> dict:
    """Cold runs (a fresh cache directory each: form factors, coefficients and sun computed)
    and warm runs (the primed cache: the same geometry and weather, so only sky vectors,
    products and metrics), each in a fresh process; medians over ``repeats``."""
    import tempfile

    cold, warm = [], []
    with tempfile.TemporaryDirectory(prefix="heliodon_annual_bench_") as tmp:
        for r in range(repeats):
            cache = Path(tmp) / f"cold{r}"
            cold.append(in_child(heliodon_child, mf, quality, str(args.weather), str(cache), clear))
        primed = Path(tmp) / "cold0"
        for _ in range(repeats):
            warm.append(in_child(heliodon_child, mf, quality, str(args.weather), str(primed), clear))
    return {"cold": cold, "warm": warm}


# --------------------------------------------------------------------------- table


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def fmt_row(cells, widths) -> str:
    return (
        "| "
        + " | ".join(
            f"{c:<{w}}" if i == 0 else f"{c:>{w}}" for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        )
        + " |"
    )


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return [fmt_row(header, widths), sep, *(fmt_row([str(c) for c in r], widths) for r in rows)]


def versions() -> str:
    import platform

    import pyradiance

    cpu = "?"
    try:
        cpu = next(
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        )
    except (OSError, StopIteration):
        pass
    return (
        f"CPU {cpu}, {len(os.sched_getaffinity(0))} usable cores; Python {platform.python_version()}, "
        f"numpy {np.__version__}, pyradiance {pyradiance.__version__}"
    )


def report(
    args,
    rad: dict,
    hel: dict | None,
    hel_error: str | None,
    clear: list[int],
    weather,
    sun,
    occ,
    areas,
    check=None,
):
    """The markdown lines and the JSON document of the comparison."""
    n_set = len(areas)
    occ_idx = np.flatnonzero(occ)
    lines = [
        f"# Heliodon vs Radiance, annual: sidelit office, {CHICAGO_EPW if args.weather.name == CHICAGO_EPW else args.weather.name}",
        "",
        f"{versions()}",
        f"load average before {args.load_before}, after {args.load_after} "
        "(a shared machine: rerun on an idle one for the figures that count)",
        f"mode: {'--quick (smoke run: low Radiance settings, Heliodon draft, 1 repeat)' if args.quick else 'full'}; "
        f"sensors: {rad['n']} ({n_set} in the metric set 'df grid'); occupied hours: {int(occ.sum())} "
        f"(LM-83 08:00-18:00, {TIME_ZONE} local clock); no shade groups (no LM-83 operation)",
        "",
        "Radiance settings (-lw = 1/-ad; rcontrib has no ambient cache):",
        "",
    ]
    for k, v in rad["params"].items():
        lines.append(f"- {k}: `{v}`")
    lines.append("")

    # ---- times
    times = rad["times_s"]
    rss = rad["rss_mib"]
    rows = [[k, f"{v:.2f}", f"{rss[k]:.0f}" if k in rss else "–"] for k, v in times.items()]
    lines += [
        "## Radiance stages (one run each)",
        "",
        "compose: reading the matrices and the numpy products of the exact-sun method (DC_d·S_sun,",
        "C_sun·E_dn), numpy in the benchmark's own process (no RSS of its own: –); peak RSS per stage",
        "from GNU time (the program and the children it waited for, rcontrib under rfluxmtx).",
        "",
        *table(["stage", "wall [s]", "peak RSS [MiB]"], rows),
        "",
    ]
    e2e = {
        "Radiance two-phase MF1": radiance_end_to_end_s(times, 1, False),
        "Radiance two-phase MF4": radiance_end_to_end_s(times, 4, False),
        "Radiance exact sun MF1": radiance_end_to_end_s(times, 1, True),
        "Radiance exact sun MF4": radiance_end_to_end_s(times, 4, True),
    }
    base = e2e["Radiance two-phase MF1"]
    peaks = {
        f"Radiance {kind} MF{mf}": radiance_peak_rss_mib(rss, mf, exact)
        for exact, kind in ((False, "two-phase"), (True, "exact sun"))
        for mf in (1, 4)
    }
    doc: dict = {
        "radiance": {"times_s": times, "rss_mib": rss, "end_to_end_s": e2e, "peak_rss_mib": peaks},
    }
    e2e_rows = [[k, f"{v:.2f}", f"{base / v:.2f}", "1", f"{peaks[k]:.0f}"] for k, v in e2e.items()]
    metrics_cols: dict[str, dict] = {}
    for mf in (1, 4):
        m = rad["mf"][mf]
        metrics_cols[f"Radiance 2-phase MF{mf}"] = metrics_of(
            m["total_lx"][occ_idx][:, :n_set], m["direct_patch_sun_lx"][occ_idx][:, :n_set], areas
        )
    for mf in (1, 4):
        m = rad["mf"][mf]
        metrics_cols[f"Radiance exact sun MF{mf}"] = metrics_of(
            m["exact_sun_lx"][occ_idx][:, :n_set], rad["direct_exact_lx"][occ_idx][:, :n_set], areas
        )
    if check is not None:
        m = check["mf"][1]
        metrics_cols["Radiance exact sun MF1, ¼ -ad"] = metrics_of(
            m["exact_sun_lx"][occ_idx][:, :n_set], check["direct_exact_lx"][occ_idx][:, :n_set], areas
        )
    ref_name = REFERENCE_COLUMN
    if hel is not None:
        for mode in ("cold", "warm"):
            runs = hel[mode]
            s = [r["seconds"] for r in runs]
            e2e_rows.append(
                [
                    f"Heliodon {args.quality} {mode} (MF{args.mf})",
                    f"{_median(s):.2f}",
                    f"{base / _median(s):.2f}",
                    str(len(runs)),
                    f"{_median([r['peak_rss_mib'] for r in runs]):.0f} "
                    f"(Δ {_median([r['peak_rss_mib'] - r['rss_before_mib'] for r in runs]):.0f})",
                ]
            )
        stage_names = list(dict.fromkeys(k for r in hel["cold"] for k in r["stages_s"]))
        srows = [
            [
                k,
                f"{_median([r['stages_s'].get(k, 0.0) for r in hel['cold']]):.2f}",
                f"{_median([r['stages_s'].get(k, 0.0) for r in hel['warm']]):.2f}",
            ]
            for k in stage_names
        ]
        srows.append(
            [
                "weather file read (outside simulate_annual)",
                f"{_median([r['weather_s'] for r in hel['cold']]):.2f}",
                f"{_median([r['weather_s'] for r in hel['warm']]):.2f}",
            ]
        )
        lines += [
            f"## Heliodon stages (progress stages of simulate_annual; medians of {len(hel['cold'])} runs, each in a fresh process)",
            "",
            *table(["stage", "cold [s]", "warm [s]"], srows),
            "",
        ]
        h0 = hel["cold"][0]
        metrics_cols[f"Heliodon {args.quality}"] = metrics_of(
            h0["illuminance_lx"], h0["direct_sun_lx"], areas
        )
        doc["heliodon"] = {
            mode: [
                {
                    k: v
                    for k, v in r.items()
                    if k
                    in (
                        "seconds",
                        "weather_s",
                        "stages_s",
                        "timings_s",
                        "peak_rss_mib",
                        "rss_before_mib",
                        "own_metrics",
                        "sun_hours",
                        "patches",
                    )
                }
                for r in hel[mode]
            ]
            for mode in ("cold", "warm")
        }
    lines += [
        "## End to end",
        "",
        "Radiance: the sum of its stages above (the clear-hour rtrace runs excluded); peak RSS is the",
        "largest single Radiance process. Heliodon: `simulate_annual` (sky vectors, coefficients with",
        "form factors, sun, products, metrics; weather already read); peak RSS of the whole process",
        "(Δ: less its size after imports and scene validation, about the interpreter's own).",
        "",
        *table(["run", "wall [s]", "Radiance 2-phase MF1 / this", "runs", "peak RSS [MiB]"], e2e_rows),
        "",
    ]
    if hel is None:
        lines += [f"Heliodon: not run ({hel_error})", ""]
    else:
        cold = _median([r["seconds"] for r in hel["cold"]])
        cores = len(os.sched_getaffinity(0))
        peak_load = max(args.load_before[0], args.load_after[0])
        verdict = "met" if base / cold >= 2.5 else "NOT met"
        if peak_load > BUSY_LOAD_PER_CORE * cores:  # the two sides ran under different loads
            verdict = (
                f"not judged: load average up to {peak_load:.1f} on {cores} cores "
                "(each side's time depends on the load it met); re-run on an idle machine"
            )
        lines.append(
            f"Target: Heliodon {args.quality} cold ≥ 2.5× faster than Radiance two-phase MF1: "
            f"{base / cold:.2f}× → {verdict}"
        )
        lines.append("")
    doc["end_to_end_rows"] = e2e_rows

    # ---- metrics
    names = list(metrics_cols)
    keys = list(next(iter(metrics_cols.values())))
    mrows = []
    hel_name = f"Heliodon {args.quality}"
    for k in keys:
        row = [k, *(f"{metrics_cols[c][k]:.1f}" for c in names)]
        if hel_name in metrics_cols:
            d = metrics_cols[hel_name][k] - metrics_cols[ref_name][k]
            row.append(f"{d:+.1f} {'ok' if abs(d) <= 2.0 else 'OUT'}")
        mrows.append(row)
    header = ["metric (df grid, area-weighted)", *names]
    if hel_name in metrics_cols:
        header.append(f"Heliodon − {ref_name} (target ±2)")
    lines += [
        "## Metrics",
        "",
        "All from the same engine.annual.metrics functions on each program's hourly illuminance;",
        "ASE from the direct sun only: patch sun (DC_d·S_sun) for the two-phase columns, the exact",
        "solar discs for the exact-sun columns, Heliodon's shadow rays.",
        "",
        *table(header, mrows),
        "",
    ]
    if hel_name in metrics_cols:
        worst = max(abs(metrics_cols[hel_name][k] - metrics_cols[ref_name][k]) for k in keys)
        lines += [
            f"Target: every metric within 2 points of {ref_name}: largest difference {worst:.1f} → "
            f"{'met' if worst <= 2.0 else 'NOT met'}.",
            "",
        ]
    clipped = ", ".join(f"MF{mf} {rad['mf'][mf]['negative_clipped']}" for mf in (1, 4))
    lines += [
        f"Exact-sun (hour, sensor) values below 0 set to 0 (DC and DC_d noise): {clipped} "
        f"of {weather.n_hours * rad['n']}.",
        "",
    ]
    doc["metrics"] = metrics_cols

    # ---- clear hours
    stamps = weather.hour_end_local_standard
    crow = []
    doc["clear_hours"] = {}
    for k in clear:
        c = rad["clear"][k]
        ref = c["rtrace_lx"][:n_set]
        entry = {
            "record": k,
            "hour_end_local_standard": str(stamps[k]),
            "dni_w_m2": c["dni"],
            "dhi_w_m2": c["dhi"],
            "rtrace_s": c["seconds"],
            "rtrace_mean_lx": float(ref.mean()),
        }
        cells = [
            f"{str(stamps[k])[:16]} (alt {sun.altitude_deg[k]:.0f}°, az {sun.azimuth_deg[k]:.0f}°)",
            f"{c['dni']:.0f}/{c['dhi']:.0f}",
            f"{ref.mean():.0f}",
        ]
        for mf in (1, 4):
            for kind in ("total_lx", "exact_sun_lx"):
                err = hour_errors(rad["mf"][mf][kind][k][:n_set], ref)
                entry[f"radiance {kind} MF{mf}"] = err
                cells.append(f"{err['rms_pct']:.1f} ({err['mean_pct']:+.1f})")
        if hel is not None and k in hel["cold"][0]["clear_lx"]:
            err = hour_errors(hel["cold"][0]["clear_lx"][k], ref)
            entry["heliodon"] = err
            cells.append(f"{err['rms_pct']:.1f} ({err['mean_pct']:+.1f})")
        doc["clear_hours"][str(k)] = entry
        crow.append(cells)
    ch = [
        "clear hour (end, local standard)",
        "DNI/DHI [W/m²]",
        "rtrace mean [lx]",
        "2-ph MF1",
        "exact MF1",
        "2-ph MF4",
        "exact MF4",
    ]
    if hel is not None:
        ch.append(f"Heliodon {args.quality}")
    lines += [
        "## Single clear hours against rtrace (gendaylit Perez sky + sun)",
        "",
        "rms of the per-sensor relative difference [%] (mean difference in brackets), df grid.",
        "",
        *table(ch, crow),
        "",
    ]
    if hel is not None:
        lines += diagnosis(rad, hel, weather, sun, occ_idx, n_set, args)
    return lines, doc


def black_doc(doc: dict) -> dict:
    """The scene with every reflectance 0 (glazing keeps its τ): only light straight through
    the openings reaches a sensor."""
    d = json.loads(json.dumps(doc))
    for m in d["materials"].values():
        m["reflectance"] = 0.0
    return d


def _ratio_cells(h: np.ndarray, r: np.ndarray, mean: bool = False) -> list[str]:
    """Radiance's and Heliodon's sums over the sensors (means with ``mean``), Σ Heliodon /
    Σ Radiance − 1 and the rms of the per-sensor relative difference [%]."""
    per = h / np.where(np.abs(r) > 1e-12, r, np.nan) - 1
    agg = np.mean if mean else np.sum
    return [
        f"{agg(r):.4g}",
        f"{agg(h):.4g}",
        f"{100 * (h.sum() / r.sum() - 1):+.1f} %",
        f"{100 * np.sqrt(np.nanmean(per**2)):.1f} %",
    ]


def diagnosis(rad, hel, weather, sun, occ_idx, n_set, args) -> list[str]:
    """Where the hourly illuminance differs, one light path at a time, over the df grid:
    coefficients (room and black room) under the same skies, the sky vectors themselves,
    direct sun with the same E_dn, and the interreflected sun as what remains."""
    from engine.annual.coefficients import daylight_coefficients
    from engine.annual.perez_vector import perez_sky_vectors
    from engine.scene import load_scene
    from engine.sky.subdivision import tregenza_patches

    h0 = hel["cold"][0]
    doc = annual_doc(args.mf, args.quality)
    cache = args.work / "heliodon_cache"
    c_h = daylight_coefficients(load_scene(doc), subdivision=1, cache_dir=cache).sensor_lx_per_cd_m2.sum(0)
    c_hd = daylight_coefficients(
        load_scene(black_doc(doc)), subdivision=1, cache_dir=cache
    ).sensor_lx_per_cd_m2
    c_hd = c_hd.sum(0)
    # Radiance's columns: ground first; Heliodon's: ground last
    # Radiance's coefficient files of this run (--work); columns ground first, Heliodon's last
    c_r = np.roll(read_matrix(args.work / "dc_mf1.mtx") @ RGB_TO_Y, -1, axis=1)[:n_set]
    c_rd = np.roll(read_matrix(args.work / "dcd_mf1.mtx") @ RGB_TO_Y, -1, axis=1)[:n_set]
    c_h, c_hd = c_h[:n_set], c_hd[:n_set]
    rows = [
        [
            "uniform sky L = 1, direct (black room) [lx]",
            *_ratio_cells(c_hd[:, :-1].sum(1), c_rd[:, :-1].sum(1), mean=True),
        ],
        ["uniform sky L = 1, total [lx]", *_ratio_cells(c_h[:, :-1].sum(1), c_r[:, :-1].sum(1), mean=True)],
        [
            "uniform sky L = 1, interreflected [lx]",
            *_ratio_cells(
                c_h[:, :-1].sum(1) - c_hd[:, :-1].sum(1), c_r[:, :-1].sum(1) - c_rd[:, :-1].sum(1), mean=True
            ),
        ],
        ["ground L = 1, total [lx]", *_ratio_cells(c_h[:, -1], c_r[:, -1], mean=True)],
    ]
    # the same Heliodon sky vectors through both programs' coefficients (occupied hours)
    sky = perez_sky_vectors(weather, sun, ground_reflectance=0.2, subdivision=1)
    s_h = sky.luminance_cd_m2[occ_idx]
    rows.append(
        [
            "Heliodon's skies, sky + ground, occupied [Mlx h]",
            *_ratio_cells((s_h @ c_h.T).sum(0) / 1e6, (s_h @ c_r.T).sum(0) / 1e6),
        ]
    )
    # Radiance's own sky vectors (gendaymtx -s: no sun), ground first
    s_r = luminous(read_matrix(args.work / "skyonly_mf1.smx")).T[occ_idx]
    s_r = np.roll(s_r, -1, axis=1)  # [cd/m²]
    rows.append(
        [
            "sky vectors through Radiance's DC: Heliodon's vs gendaymtx's [Mlx h]",
            *_ratio_cells((s_h @ c_r.T).sum(0) / 1e6, (s_r @ c_r.T).sum(0) / 1e6),
        ]
    )
    # direct sun: the same E_dn (Heliodon's) through both programs' shadow tests
    e_dn_h = sky.direct_normal_lx
    e_dn_r = rad["direct_normal_lx"]
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(e_dn_r > 0, e_dn_h / e_dn_r, 0.0)
    direct_r_same = rad["direct_exact_lx"][occ_idx][:, :n_set] * scale[occ_idx, None]
    direct_h = h0["direct_sun_lx"].astype(float)
    rows.append(
        [
            "direct sun, both with Heliodon's E_dn, occupied [Mlx h]",
            *_ratio_cells(direct_h.sum(0) / 1e6, direct_r_same.sum(0) / 1e6),
        ]
    )
    _, omega = tregenza_patches()
    cos_omega = omega * tregenza_patches()[0][:, 2]
    e_dh_r = (s_r[:, :-1] @ cos_omega).sum()  # occupied hours only, as s_r
    e_dh_h = (s_h[:, :-1] @ cos_omega).sum()
    rows.append(
        [
            "diffuse horizontal illuminance, occupied hours [Mlx h]",
            f"{e_dh_r / 1e6:.4g}",
            f"{e_dh_h / 1e6:.4g}",
            f"{100 * (e_dh_h / e_dh_r - 1):+.1f} %",
            "",
        ]
    )
    rows.append(
        [
            "direct-normal illuminance of the year [Mlx h]",
            f"{e_dn_r.sum() / 1e6:.4g}",
            f"{e_dn_h.sum() / 1e6:.4g}",
            f"{100 * (e_dn_h.sum() / e_dn_r.sum() - 1):+.1f} %",
            "",
        ]
    )
    # interreflected sun: what is left of each total
    ir_h = h0["illuminance_lx"].astype(float) - direct_h - s_h @ c_h.T
    m = rad["mf"][1]
    ir_r = (m["total_lx"] - m["direct_patch_sun_lx"])[occ_idx][:, :n_set] - s_r @ c_r.T
    ir_r_same = ir_r * scale[occ_idx, None]
    rows.append(
        [
            "interreflected sun, Radiance scaled to Heliodon's E_dn [Mlx h]",
            *_ratio_cells(ir_h.sum(0) / 1e6, ir_r_same.sum(0) / 1e6),
        ]
    )
    return [
        "## Diagnosis: one light path at a time",
        "",
        "df grid. Coefficient rows (per-sensor means [lx]): a uniform sky (every patch L = 1 cd/m², the ground 0) and a",
        "uniform ground through each program's MF 1 coefficients, in the room and in the black room",
        "(every reflectance 0: only light straight through the glazing). Hour rows: occupied-hour",
        "sums over the sensors (rms: of the per-sensor sums); 'Heliodon's skies' puts perez_sky_vectors through both programs' coefficients (transport",
        "only); the next row puts Heliodon's and gendaymtx's sky vectors through Radiance's",
        "(the sky model and weather conversion only). Direct sun uses Heliodon's E_dn on both sides",
        "(shadow rays only). Interreflected sun = total − direct − sky (Radiance: the patch sun's",
        "interreflection, DC·S_sun − DC_d·S_sun, scaled hour by hour to Heliodon's E_dn).",
        "",
        *table(["quantity", "Radiance", f"Heliodon {args.quality}", "Σ H / Σ R − 1", "rms per sensor"], rows),
        "",
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--weather", type=Path, default=None, help=f"EPW (default ../shared/data/weather/{CHICAGO_EPW})"
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: low Radiance settings, Heliodon draft, 1 repeat, 1 clear hour",
    )
    ap.add_argument(
        "--repeats", type=int, default=None, help="Heliodon runs per mode (default 3; 1 with --quick)"
    )
    ap.add_argument(
        "--clear-hours", type=int, default=None, help="clear hours against rtrace (default 4; 1 with --quick)"
    )
    ap.add_argument("--quality", default=None, help="Heliodon quality (default standard; draft with --quick)")
    ap.add_argument("--mf", type=int, default=1, help="Heliodon's sky subdivision (default 1)")
    ap.add_argument("--nproc", type=int, default=2, help="Radiance -n")
    ap.add_argument("--no-heliodon", action="store_true", help="only the Radiance side")
    ap.add_argument(
        "--reuse-radiance",
        action="store_true",
        help="take the Radiance side from the last run in --work (its times as measured then); run Heliodon",
    )
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="rebuild the tables from the last run's raw results in --work",
    )
    ap.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "heliodon_annual_vs_radiance")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parent / "results",
        help="where annual_vs_radiance.md/.json go",
    )
    args = ap.parse_args()
    args.load_before = tuple(round(x, 2) for x in os.getloadavg())
    args.weather = (args.weather or default_epw()).resolve()
    args.repeats = args.repeats or (1 if args.quick else 3)
    args.quality = args.quality or ("draft" if args.quick else "standard")
    n_clear = args.clear_hours if args.clear_hours is not None else (1 if args.quick else 4)
    p = QUICK if args.quick else REFERENCE

    from engine.annual.run import occupancy_of
    from engine.annual.weather import read_weather, sun_positions
    from engine.scene import load_scene
    from engine.sensors import sensor_point_areas_m2

    scene = load_scene(annual_doc(args.mf, args.quality))
    weather = read_weather(args.weather)
    sun = sun_positions(weather)
    occ = occupancy_of(scene.annual, weather).mask
    areas = sensor_point_areas_m2(scene, scene.sensors[0])
    clear = pick_clear_hours(weather, sun, occ, n_clear)
    print(f"load average {args.load_before}; clear hours {clear}", flush=True)

    raw = args.work / ("raw_quick.pickle" if args.quick else "raw.pickle")
    saved = None
    if args.report_only or args.reuse_radiance:
        with raw.open("rb") as f:
            saved = pickle.load(f)
    if args.report_only:
        hel, hel_error, rad, check, (args.load_before, args.load_after) = saved
    else:
        # Heliodon first, from a small parent: a child's ru_maxrss starts at its parent's size
        hel, hel_error = None, None
        if not args.no_heliodon:
            try:
                hel = heliodon_side(args, args.mf, args.quality, args.repeats, clear)
            except ImportError as exc:  # a missing piece of the annual pipeline
                hel_error = f"{type(exc).__name__}: {exc}"
            print("Heliodon done", flush=True)
        if saved is not None:  # Radiance's load average is lost: the table shows this run's
            rad, check = saved[2], saved[3]
        else:
            rad = radiance_side(args, p, args.work, (1, 4), clear, "quick" if args.quick else "reference")
            print(f"Radiance done: {rad['times_s']}", flush=True)
            check = None
            if not args.quick:  # the reference's own convergence: the same at a quarter of its -ad
                check = radiance_side(args, CHECK, args.work / "check", (1,), [], "check")
        args.load_after = tuple(round(x, 2) for x in os.getloadavg())
        args.work.mkdir(parents=True, exist_ok=True)
        with raw.open("wb") as f:
            pickle.dump((hel, hel_error, rad, check, (args.load_before, args.load_after)), f)
    lines, doc = report(args, rad, hel, hel_error, clear, weather, sun, occ, areas, check)
    text = "\n".join(lines)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "annual_vs_radiance_quick" if args.quick else "annual_vs_radiance"
    (args.out / f"{stem}.md").write_text(text + "\n")
    doc["command"] = " ".join(sys.argv)
    doc["load_average_before"] = args.load_before
    doc["load_average_after"] = args.load_after
    (args.out / f"{stem}.json").write_text(json.dumps(doc, indent=1, default=_jsonable) + "\n")
    return 0


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "2")
    raise SystemExit(main())
