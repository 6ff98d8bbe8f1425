"""The adaptive mesh in daylight (issue 13): uniform vs adaptive on the sidelit office.

    python benchmarks/adaptive_daylight.py          # about 4 minutes on a loaded machine
    python benchmarks/adaptive_daylight.py --quick  # one run each, not written

Scene: ``engine.rooms.sidelit_office`` (``examples/sidelit_office.json``: 6 × 8 × 3 m, a
5 × 1.5 m window of τ 0.7 in the south wall, two desks, a workplane grid and two desk
points) under the CIE overcast sky and under the CIE clear sky (type 12) with the sun at
35° altitude, 200° azimuth (the test's, tests/engine/hierarchical/test_adaptive_daylight.py).

Rows: the uniform mesh at 1 m (the adaptive run's roots, unrefined) and at the 'standard'
0.25 m, and the adaptive mesh (1 m roots, ``mesh_levels`` 3: leaves down to 12.5 cm,
``mesh_tolerance`` 0.5). Time: median of ``REPEATS`` runs of ``simulate`` in a fresh
child. Error: every sensor against a converged fine run (uniform, 12.5 cm patches,
'high' rays: 4096 per patch, 8192 per sensor), worst and rms over the reference mean; the
reference's own noise (rms of its ``noise_lx`` over its mean) is printed beside it.

The machine is shared: the load average is printed with the table; times are to be
re-run on an idle machine (the lead does that before quoting them).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.adaptive_error_split import errors_pct, noise_rms_pct, simulate_runs  # noqa: E402
from benchmarks.engine_bench import in_child, load_line  # noqa: E402
from tests.engine.hierarchical.test_adaptive_daylight import CLEAR  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "adaptive_daylight.md"
REPEATS = 3
SKIES = {"CIE overcast": None, "CIE clear (type 12) with sun": CLEAR}
CASES = {
    "uniform 1 m": {"patch_size_m": 1.0},
    "uniform 0.25 m (standard)": {},
    "adaptive, 1 m roots to 12.5 cm": {"patch_size_m": 1.0, "mesh": "adaptive"},
}
REFERENCE = {"quality": "high", "patch_size_m": 0.125}


def run_case(sky: str, settings: dict, repeats: int) -> dict:
    """In a child: ``simulate`` ``repeats`` times; times [s], counts, sensors, balance."""
    from engine.rooms import sidelit_office
    from engine.scene import load_scene

    doc = sidelit_office(sky=SKIES[sky])
    doc["settings"] = {**doc["settings"], **settings}
    scene = load_scene(doc)
    times, sol = simulate_runs(scene, repeats)
    d = sol.document
    return {
        "time_s": statistics.median(times),
        "patches": sol.patches.n_patches,
        "mesh": d.get("mesh"),
        "sensors": np.concatenate([s.illuminance_lx for s in sol.sensors]).tolist(),
        "noise": np.concatenate([s.noise_lx for s in sol.sensors]).tolist(),
        "balance": float(sol.energy.balance_error),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeats = 1 if args.quick else REPEATS
    before = os.getloadavg()
    lines = [
        "# The adaptive mesh in daylight (benchmarks/adaptive_daylight.py)",
        "",
        f"{os.cpu_count()} logical cores, shared with other work: **re-run on an idle machine** "
        "before quoting times (the lead does).",
        "",
        f"Sidelit office (engine.rooms.sidelit_office). Time: median of {repeats} runs of "
        "`simulate` in a fresh child. Error: every sensor (workplane grid and desk points) "
        "against a converged uniform run (12.5 cm patches, 'high' rays), worst and rms over "
        "the reference mean.",
        "",
    ]
    for sky in SKIES:
        print(sky, flush=True)
        ref = in_child(run_case, sky, REFERENCE, 1)
        truth = np.asarray(ref["sensors"])
        ref_noise = noise_rms_pct(ref["noise"], truth)
        lines += [
            f"## {sky}",
            "",
            f"reference: {ref['patches']} patches, {ref['time_s']:.1f} s, mean {truth.mean():.1f} lx, "
            f"its own noise {ref_noise:.3f} % rms",
            "",
            "| mesh | patches (leaves) | leaves per level | time [s] | vs uniform 0.25 m | worst | rms "
            "| mean | energy balance |",
            "|---|---:|---|---:|---:|---:|---:|---:|---:|",
        ]
        rows = []
        for label, settings in CASES.items():
            r = in_child(run_case, sky, settings, repeats)
            print(label, r["time_s"], r["patches"], flush=True)
            rows.append((label, r))
        base = rows[1][1]["time_s"]
        for label, r in rows:
            w, rms = errors_pct(r["sensors"], truth)
            mean = 100 * (np.mean(r["sensors"]) / truth.mean() - 1)
            levels = " / ".join(str(x) for x in r["mesh"]["leaves_per_level"]) if r["mesh"] else "–"
            leaves = f"{r['patches']} ({r['mesh']['leaf_elements']})" if r["mesh"] else str(r["patches"])
            lines.append(
                f"| {label} | {leaves} | {levels} | {r['time_s']:.2f} | {r['time_s'] / base:.2f} | "
                f"{w:.2f} % | {rms:.3f} % | {mean:+.3f} % | {100 * r['balance']:+.3f} % |"
            )
        lines.append("")
    lines.append(load_line(before, os.getloadavg()))
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.quick:
        OUT.write_text(text)
        print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
