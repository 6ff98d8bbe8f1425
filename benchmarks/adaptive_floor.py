"""The adaptive mesh on the issue's own scene (issue 13): sensor error against elements,
time and peak memory on the open-plan floor, uniform meshes against adaptive ones.

    python benchmarks/adaptive_floor.py                   # 8 minutes at load 2-4 on 2 cores (less idle)
    python benchmarks/adaptive_floor.py --quick           # one run each, four cases (~2 minutes), no file written
    python benchmarks/adaptive_floor.py --make-reference  # recompute the cached reference (minutes)

Scene: ``benchmarks/scale_bench.open_plan_floor`` (30 × 20 × 3 m, 24 panels in 4 groups,
24 desks, electric light only, its workplane sensor grid), 'standard' rays.

Reference (cached in ``benchmarks/results/adaptive_floor_reference.npz``, with how it was
made): the uniform pipeline on the 0.128 m mesh (100,718 patches) at 'high' rays, 4096
rays per patch and 8192 per sensor, seed ``REFERENCE_SEED`` (a seed no run of the table
uses, so its Monte Carlo noise is independent of theirs). Its own noise (the sensors'
``noise_lx``, rms over the mean) is printed with it. It shares the 100k uniform row's
mesh, so that row's error against it is its Monte Carlo noise (plus the two runs' noise
together), not its mesh error; the coarser uniform rows show how the mesh error grows.

Rows: the uniform mesh at four patch sizes (about 10k, 25k, 50k and 100k patches) and
``settings.mesh = "adaptive"`` at several root sizes, levels and tolerances. Each run is a
fresh spawned child (peak RSS its own high-water mark, import and scene validation
included); time is ``simulate`` alone, the median of ``REPEATS`` runs in that child. Error:
every sensor of the grid against the reference, worst and rms over the reference mean.
Ratios are against the 100k uniform row measured in the same run.

The machine may be shared: the load average is printed before and after; time figures
are to be re-run on an idle machine before they are quoted.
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
from benchmarks.engine_bench import in_child, load_line, peak_rss_mib  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "adaptive_floor.md"
REFERENCE = ROOT / "benchmarks" / "results" / "adaptive_floor_reference.npz"
REFERENCE_SIZE_M = 0.128
REFERENCE_SEED = 7
REPEATS = 3
UNIFORM_M = (0.41, 0.25, 0.182, 0.128)
"""Uniform patch sizes [m]: about 10k, 26k, 50k and 100k patches (scale_bench.SIZES)."""
ADAPTIVE = (
    # (root patch size [m], mesh_levels, mesh_tolerance)
    (2.0, 4, 0.5),
    (1.0, 3, 0.5),
    (2.0, 2, 0.1),
    (2.0, 2, 0.03),
    (1.0, 1, 0.03),
)
"""Adaptive settings: the two the lead first tried (the default tolerance 0.5), then
tighter tolerances on shallow meshes (on this floor the sensors' error follows the link
tolerance, mesh_tolerance × ``simulate.LINK_SHARE``, while the depth mostly costs time)."""
QUICK_UNIFORM_M = (0.41, 0.128)
QUICK_ADAPTIVE = ((2.0, 4, 0.5), (2.0, 2, 0.03))


def floor_document(settings: dict) -> dict:
    from benchmarks.scale_bench import open_plan_floor

    doc = open_plan_floor(settings.get("patch_size_m", 0.25))
    doc["settings"] = {**doc.get("settings", {}), **settings}
    return doc


def run_case(settings: dict, repeats: int) -> dict:
    """In a child: ``simulate`` the floor ``repeats`` times with ``settings``."""
    from engine.scene import Scene

    scene = Scene.model_validate(floor_document(settings))
    times, sol = simulate_runs(scene, repeats)
    grid = sol.sensors[0]
    return {
        "time_s": statistics.median(times),
        "times_s": times,
        "patches": sol.patches.n_patches,
        "counts": sol.document["counts"],
        "timings": sol.document.get("timings_s", {}),
        "points": np.asarray(grid.points_m).tolist(),
        "sensors": np.asarray(grid.illuminance_lx).tolist(),
        "noise": np.asarray(grid.noise_lx).tolist(),
        "balance": float(sol.energy.balance_error),
        "peak_mib": peak_rss_mib(),
    }


def make_reference() -> None:
    """Compute the reference in a child and cache it (module doc)."""
    settings = {"patch_size_m": REFERENCE_SIZE_M, "quality": "high", "seed": REFERENCE_SEED}
    load = os.getloadavg()
    r = in_child(run_case, settings, 1)
    np.savez(
        REFERENCE,
        points_m=np.asarray(r["points"]),
        illuminance_lx=np.asarray(r["sensors"]),
        noise_lx=np.asarray(r["noise"]),
        patches=r["patches"],
        time_s=r["time_s"],
        peak_mib=r["peak_mib"],
        load_before=np.asarray(load),
        made_by=np.asarray(
            f"benchmarks/adaptive_floor.py --make-reference: engine.pipeline.simulate, uniform mesh, "
            f"patch_size_m {REFERENCE_SIZE_M}, quality 'high' (4096 rays per patch, 8192 per sensor), "
            f"seed {REFERENCE_SEED}"
        ),
    )
    print(f"wrote {REFERENCE.relative_to(ROOT)}: {r['patches']} patches, {r['time_s']:.1f} s, "
          f"{r['peak_mib']:.0f} MiB")  # fmt: skip


def label(kind: str, key: tuple) -> str:
    if kind == "uniform":
        return f"uniform {key[0]:g} m"
    return f"adaptive {key[0]:g} m roots, {key[1]} levels, tolerance {key[2]:g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--make-reference", action="store_true")
    args = ap.parse_args()
    if args.make_reference or not REFERENCE.exists():
        make_reference()
        if args.make_reference:
            return
    ref = np.load(REFERENCE)
    truth = ref["illuminance_lx"]
    ref_noise = noise_rms_pct(ref["noise_lx"], truth)
    repeats = 1 if args.quick else REPEATS
    uniform = QUICK_UNIFORM_M if args.quick else UNIFORM_M
    adaptive = QUICK_ADAPTIVE if args.quick else ADAPTIVE
    cases = [("uniform", (s,), {"patch_size_m": s}) for s in uniform] + [
        (
            "adaptive",
            k,
            {"mesh": "adaptive", "patch_size_m": k[0], "mesh_levels": k[1], "mesh_tolerance": k[2]},
        )
        for k in adaptive
    ]
    load_before = os.getloadavg()
    rows = []
    for kind, key, settings in cases:
        r = in_child(run_case, settings, repeats)
        if not np.allclose(np.asarray(r["points"]), ref["points_m"]):
            raise RuntimeError("the sensor grid differs from the reference's")
        print(label(kind, key), f"{r['time_s']:.2f} s", r["patches"], f"{r['peak_mib']:.0f} MiB", flush=True)
        rows.append((kind, key, r))
    load_after = os.getloadavg()
    base = next(r for kind, key, r in rows if kind == "uniform" and key[0] == REFERENCE_SIZE_M)
    lines = [
        "# The adaptive mesh on the open-plan floor (benchmarks/adaptive_floor.py)",
        "",
        f"{load_line(load_before, load_after)}; {os.cpu_count()} logical cores.",
        "",
        "Scene: `scale_bench.open_plan_floor` (30 × 20 × 3 m, 24 panels in 4 groups, 24 desks, electric "
        f"light only), its workplane grid ({len(truth)} sensors), 'standard' rays. Time: `simulate`, median "
        f"of {repeats} run(s) in a fresh child; peak RSS: the child's high-water mark. Error: every sensor "
        "against the reference, worst and rms over the reference mean. Ratios: the 100k uniform row's "
        "time and peak RSS over the row's (same run).",
        "",
        f"Reference: {ref['made_by']!s}; {int(ref['patches'])} patches, mean {truth.mean():.2f} lx, its "
        f"own noise {ref_noise:.3f} % rms (it took {float(ref['time_s']):.0f} s, {float(ref['peak_mib']):.0f} "
        f"MiB, at load {float(ref['load_before'][0]):.1f}).",
        "",
        "| mesh | patches (leaves) | roots | links (element + cluster) | time [s] | × faster | peak RSS [MiB] "
        "| × smaller | worst | rms | mean | own noise (rms) | energy balance |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for kind, key, r in rows:
        lx = np.asarray(r["sensors"])
        w, rms = errors_pct(lx, truth)
        mean = 100 * (lx.mean() / truth.mean() - 1)
        noise = noise_rms_pct(r["noise"], truth)
        c = r["counts"]
        links = f"{c['links']:,} + {c['cluster_links']:,}" if "links" in c else "–"
        roots = f"{c['root_elements']:,}" if "root_elements" in c else "–"
        lines.append(
            f"| {label(kind, key)} | {r['patches']:,} | {roots} | {links} | {r['time_s']:.2f} | "
            f"{base['time_s'] / r['time_s']:.2f} | {r['peak_mib']:.0f} | {base['peak_mib'] / r['peak_mib']:.2f} | "
            f"{w:.2f} % | {rms:.3f} % | {mean:+.3f} % | {noise:.3f} % | {100 * r['balance']:+.3f} % |"
        )
    lines += ["", "Stage times [s] (the result document's `timings_s`, last run):", ""]
    stages = sorted({k for _, _, r in rows for k in r["timings"]} - {"total"})
    lines += [
        "| mesh | " + " | ".join(stages) + " |",
        "|---|" + "---:|" * len(stages),
    ]
    for kind, key, r in rows:
        t = r["timings"]
        lines.append(
            f"| {label(kind, key)} | " + " | ".join(f"{t.get(s, float('nan')):.2f}" for s in stages) + " |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.quick:
        OUT.write_text(text)
        print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
