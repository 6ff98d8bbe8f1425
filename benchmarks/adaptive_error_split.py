"""Adaptive vs uniform meshes (issue 13): error at sensors against elements and time.

    python benchmarks/adaptive_error_split.py            # about 3 minutes on a loaded machine
    python benchmarks/adaptive_error_split.py --quick    # one adaptive tolerance, one repeat

The desk-under-a-panel room of tests/engine/hierarchical and its 20 × 20 floor grid
(0.15 m spacing). Reference: the converged run of that test (uniform 6.25 cm elements,
link tolerance 0.25 lm/m², sensors read E₀ at the point plus the indirect gathered
through its hierarchy with 0.02 lx sensor links).

Table 1, ``engine.hierarchical`` on uniform and adaptive meshes (link tolerance 1 lm/m²):
leaf elements, links, the worst and rms sensor error over the reference mean for the two
readouts (at the point: E₀ there + gathered indirect, 0.1 lx sensor links, as the
pipeline reads sensors; on the leaf: the leaf's piecewise-constant illuminance, what
pictures and surface entries show), the solve time and the point readout's time.

Table 2, the pipeline end to end (``engine.pipeline.simulate``, the floor grid as a point
sensor set, ``draft`` rays except where named): the uniform mesh at three patch sizes
against ``settings.mesh = "adaptive"`` from 0.5 m patches; patches (leaves for the
adaptive mesh), median time of ``REPEATS`` runs (no geometry cache), the ratio to the
12.5 cm uniform run's time measured in the same run, sensor error against the reference.

Figures come from a machine shared with other work: the load average is printed with
them; re-run on an idle machine before quoting times.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from engine.hierarchical import (  # noqa: E402
    HierarchySettings,
    hierarchical_radiosity,
    leaf_irradiance_at_lx,
    scene_sources,
    sensor_illuminance_lx,
)
from engine.pipeline import simulate  # noqa: E402
from engine.scene import load_scene  # noqa: E402
from tests.engine.hierarchical.test_hierarchical import desk_room, floor_sensors  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "adaptive_error_split.md"
GRID = 20
REPEATS = 3
COMMON = {"root_size_m": 0.5, "link_tolerance_lm_m2": 1.0}


def timed(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def errors_pct(lx, truth) -> tuple[float, float]:
    """(worst, rms) of |lx − truth| over truth's mean [%]."""
    e = np.abs(lx - truth) / truth.mean()
    return 100 * float(e.max()), 100 * float(np.sqrt(np.mean(e**2)))


def noise_rms_pct(noise_lx, truth) -> float:
    """rms of a run's own noise estimate (per sensor [lx]) over truth's mean [%]."""
    return 100 * float(np.sqrt(np.mean(np.asarray(noise_lx) ** 2)) / np.mean(truth))


def simulate_runs(scene, repeats: int) -> tuple[list[float], object]:
    """``engine.pipeline.simulate(scene)`` ``repeats`` times: (wall time of each [s], the
    last Solution)."""
    times, sol = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        sol = simulate(scene)
        times.append(time.perf_counter() - t)
    return times, sol


def engine_table(scene, pts, nrm, truth, quick: bool) -> list[str]:
    cases = [(f"uniform {50 / 2**k:g} cm", {"mesh": "uniform", "uniform_level": k}) for k in (1, 2, 3)]
    cases += [
        (
            f"adaptive to 6.25 cm, {tol:g} lx oracle",
            {"mesh": "adaptive", "max_level": 3, "direct_tolerance_lx": tol},
        )
        for tol in ((30.0,) if quick else (60.0, 30.0, 10.0))
    ]
    sources = scene_sources(scene)
    lines = [
        "| mesh | leaf elements | links | at the point: worst | rms | on the leaf: worst | rms "
        "| solve [s] | sensors [s] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, kw in cases:
        sol, t_solve = timed(
            lambda kw=kw: hierarchical_radiosity(scene, HierarchySettings(**COMMON, **kw)), 1
        )
        at, t_sensors = timed(lambda sol=sol: sum(sensor_illuminance_lx(sol, sources, pts, nrm, 0.1)), 1)
        wp, rp = errors_pct(at, truth)
        wl, rl = errors_pct(leaf_irradiance_at_lx(sol, pts, nrm), truth)
        lines.append(
            f"| {label} | {sol.n_elements} | {len(sol.links)} | {wp:.2f} % | {rp:.3f} % | {wl:.2f} % | "
            f"{rl:.2f} % | {t_solve:.2f} | {t_sensors:.2f} |"
        )
        print(lines[-1], flush=True)
    return lines


def pipeline_table(pts, nrm, truth, quick: bool) -> list[str]:
    doc = desk_room().model_dump(mode="json")
    doc["sensors"] = [{"name": "floor", "type": "points", "points": pts.tolist(), "normals": nrm.tolist()}]
    cases = [
        (f"uniform {100 * s:g} cm", {"patch_size_m": s, "quality": "draft"}) for s in (0.25, 0.125, 0.0625)
    ]
    cases += [
        ("uniform 12.5 cm, standard rays", {"patch_size_m": 0.125, "quality": "standard"}),
        *[
            (
                f"adaptive from 50 cm, 3 levels, tolerance {tol:g}",
                {"patch_size_m": 0.5, "quality": "draft", "mesh": "adaptive", "mesh_tolerance": tol},
            )
            for tol in ((0.5,) if quick else (1.0, 0.5, 0.25))
        ],
    ]
    repeats = 1 if quick else REPEATS
    rows, base = [], None
    for label, settings in cases:
        scene = load_scene({**doc, "settings": settings})
        sol, t = timed(lambda scene=scene: simulate(scene), repeats)
        if label == "uniform 12.5 cm":
            base = t
        w, r = errors_pct(sol.sensors[0].illuminance_lx, truth)
        rows.append((label, sol.patches.n_patches, t, w, r, sol.energy.balance_error))
        print(rows[-1], flush=True)
    lines = [
        "| mesh | patches (leaves) | time [s] | vs uniform 12.5 cm | worst | rms | energy balance |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, n, t, w, r, bal in rows:
        lines.append(
            f"| {label} | {n} | {t:.2f} | {t / base:.2f} | {w:.2f} % | {r:.3f} % | {100 * bal:+.3f} % |"
        )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one adaptive tolerance per table, one repeat")
    args = ap.parse_args()
    load0 = os.getloadavg()
    scene = desk_room()
    pts, nrm = floor_sensors(GRID)
    t = time.perf_counter()
    reference = hierarchical_radiosity(
        scene, HierarchySettings(mesh="uniform", uniform_level=3, root_size_m=0.5, link_tolerance_lm_m2=0.25)
    )
    truth = sum(sensor_illuminance_lx(reference, scene_sources(scene), pts, nrm, 0.02))
    t_ref = time.perf_counter() - t
    one = engine_table(scene, pts, nrm, truth, args.quick)
    two = pipeline_table(pts, nrm, truth, args.quick)
    load1 = os.getloadavg()
    table = "\n".join(
        [
            "# Adaptive vs uniform: error at sensors against elements and time "
            "(benchmarks/adaptive_error_split.py)",
            "",
            f"{os.cpu_count()} CPUs, load average at start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
            f"at the end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} (a shared machine: re-run on an "
            "idle one before quoting times).",
            "",
            f"Desk under a panel, {len(pts)} floor sensors; reference (uniform 6.25 cm, 0.25 lm/m² links, "
            f"0.02 lx sensor links) mean {truth.mean():.1f} lx, {t_ref:.1f} s; errors in % of that mean.",
            "",
            "## engine.hierarchical: the two readouts",
            "",
            *one,
            "",
            "## The pipeline end to end (settings.mesh)",
            "",
            *two,
            "",
        ]
    )
    print(table)
    if not args.quick:
        OUT.write_text(table, encoding="utf-8")


if __name__ == "__main__":
    main()
