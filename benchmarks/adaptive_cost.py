"""The adaptive mesh's cost on furnished rooms (issue 13): uniform vs adaptive end to end.

    python benchmarks/adaptive_cost.py              # about 5 minutes on a loaded machine
    python benchmarks/adaptive_cost.py --quick      # one run each, no reference refinement
    python benchmarks/adaptive_cost.py --exhaustive # also the adaptive mesh linked exhaustively
                                                    # (every root pair: minutes on the office)

Scenes: ``examples/office.json`` (6 × 8 × 3 m, eight panels, two desks, 'standard'
settings) and the desk-under-a-panel room of tests/engine/hierarchical with its floor
and workplane grids (``test_adaptive_pipeline.desk_document``, 0.5 m patches, 'draft').
For each: ``engine.pipeline.simulate`` on the uniform mesh and with ``settings.mesh =
"adaptive"`` (the clustered linking, ``engine.hierarchical.clusters``), and with
``--exhaustive`` the adaptive mesh with ``HierarchySettings.clusters = False`` (every
ordered pair of roots as the first candidates, as before).

Each run is a fresh spawned child (its peak RSS its own high-water mark); time is the
median of ``REPEATS`` runs (no geometry cache is involved: the adaptive path has none and
the uniform runs are cold). Error: every sensor of the scene against a converged fine run
(the uniform pipeline at 'high' quality with patches 0.6 × the scene's size: 4096 rays
per patch, 8192 per sensor), worst and rms over the reference mean; the reference's own
Monte Carlo noise (its ``noise_lx``, rms over the mean) is printed beside it.

The machine is shared: the load average is printed with the table; times are to be
re-run on an idle machine (the lead does that before quoting them).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.adaptive_error_split import errors_pct, noise_rms_pct, simulate_runs  # noqa: E402
from benchmarks.engine_bench import in_child, peak_rss_mib  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "adaptive_cost.md"
REPEATS = 3


def office_document() -> dict:
    return json.loads((ROOT / "examples" / "office.json").read_text())


def desk_document() -> dict:
    from tests.engine.hierarchical.test_adaptive_pipeline import desk_document as doc

    return doc()


SCENES = {"office (examples/office.json)": office_document, "desk room (0.5 m, draft)": desk_document}


def run_case(
    make: str, mesh: str, repeats: int, exhaustive: bool = False, settings: dict | None = None
) -> dict:
    """In a child: ``simulate`` ``repeats`` times; times [s], counts, sensors, peak RSS."""
    import dataclasses

    from engine.scene import load_scene

    if exhaustive:
        import engine.hierarchical.simulate as hs

        plain = hs.hierarchy_settings
        hs.hierarchy_settings = lambda *a, **k: dataclasses.replace(plain(*a, **k), clusters=False)
    doc = SCENES[make]()
    doc["settings"] = {**doc.get("settings", {}), "mesh": mesh, **(settings or {})}
    scene = load_scene(doc)
    times, sol = simulate_runs(scene, repeats)
    d = sol.document
    return {
        "time_s": statistics.median(times),
        "times_s": times,
        "patches": sol.patches.n_patches,
        "counts": d["counts"],
        "timings": d.get("timings_s", {}),
        "sensors": np.concatenate([s.illuminance_lx for s in sol.sensors]).tolist(),
        "noise": np.concatenate([s.noise_lx for s in sol.sensors]).tolist(),
        "balance": float(sol.energy.balance_error),
        "peak_mib": peak_rss_mib(),
    }


def reference(make: str) -> dict:
    """The converged fine run: uniform, 'high' quality, 0.6 × the scene's patch size."""
    from engine.scene import load_scene

    size = load_scene(SCENES[make]()).settings.resolved().patch_size_m
    return in_child(run_case, make, "uniform", 1, False, {"quality": "high", "patch_size_m": 0.6 * size})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--exhaustive", action="store_true")
    args = ap.parse_args()
    repeats = 1 if args.quick else REPEATS
    load_before = os.getloadavg()
    lines = [
        "# The adaptive mesh's cost on furnished rooms (benchmarks/adaptive_cost.py)",
        "",
        f"load average (1, 5, 15 min) before: {', '.join(f'{x:.2f}' for x in load_before)}; "
        f"{os.cpu_count()} logical cores, shared with other work: **re-run on an idle machine** "
        "before quoting times (the lead does).",
        "",
        f"Time: median of {repeats} runs of `simulate` in a fresh child; peak RSS: the child's "
        "high-water mark. Error: every sensor against a converged fine run (uniform, 'high' "
        "quality, 0.6 × the patch size), worst and rms over the reference mean.",
        "",
    ]
    for make in SCENES:
        print(make, flush=True)
        ref = reference(make)
        truth = np.asarray(ref["sensors"])
        ref_noise = noise_rms_pct(ref["noise"], truth)
        cases = [("uniform", "uniform", False), ("adaptive (clustered linking)", "adaptive", False)]
        if args.exhaustive:
            cases.append(("adaptive, exhaustive linking (before)", "adaptive", True))
        rows = []
        for label, mesh, exh in cases:
            r = in_child(run_case, make, mesh, 1 if exh else repeats, exh)
            print(label, r["time_s"], r["counts"], flush=True)
            rows.append((label, r))
        base = rows[0][1]["time_s"]
        lines += [
            f"## {make}",
            "",
            f"reference: {ref['patches']} patches, mean {truth.mean():.2f} lx, its own noise "
            f"{ref_noise:.3f} % rms",
            "",
            "| mesh | patches (leaves) | links (element + cluster) | time [s] | vs uniform | peak RSS [MiB] "
            "| worst | rms | mean | energy balance | links [s] | sensors [s] |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for label, r in rows:
            w, rms = errors_pct(r["sensors"], truth)
            mean = 100 * (np.mean(r["sensors"]) / truth.mean() - 1)
            c = r["counts"]
            links = f"{c['links']} + {c['cluster_links']}" if "links" in c else "–"
            lines.append(
                f"| {label} | {r['patches']} | {links} | {r['time_s']:.2f} | {r['time_s'] / base:.2f} | "
                f"{r['peak_mib']:.0f} | {w:.2f} % | {rms:.3f} % | {mean:+.3f} % | {100 * r['balance']:+.3f} % | "
                f"{r['timings'].get('links', float('nan')):.2f} | {r['timings'].get('sensors', float('nan')):.2f} |"
            )
        lines.append("")
    load_after = os.getloadavg()
    lines.append(f"load average after: {', '.join(f'{x:.2f}' for x in load_after)}")
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.quick:
        OUT.write_text(text)
        print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
