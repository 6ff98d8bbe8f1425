"""Stage benchmark (issue 13, "Large scenes"): the patch build, the direct light and the
solve of the scale benchmark's open-plan floor (``benchmarks/scale_bench.py``: 24 panels
in 4 groups, 24 desks, 'standard' rays, a uniform mesh), against a baseline engine in the
same run.

    python benchmarks/stages_bench.py                        # 10k, 50k, 100k patches
    python benchmarks/stages_bench.py --sizes 10000 --runs 1 # a smoke run
    python benchmarks/stages_bench.py --baseline main        # the engine to compare with

Each size runs in fresh child processes (``--child``), one with this checkout's engine and
one with the baseline's (``git archive <baseline> engine``, default ``main``), so each
has its own memory high-water mark. In each: ``build_patches`` and ``direct_light``
``runs`` times (medians; tracers built and warmed first, numba compiled on a small room
first). The new engine's child also builds the form factors once (not timed here: see
scale_bench) and solves the four groups' block both ways on the same operator: the
baseline's solver (block Jacobi, ``jacobi_blocks``) and the default (GMRES,
``gmres_blocks``), each to the default relative residual. Results are checked for
sameness: patch arrays bit for bit, E₀ to a relative 1e-12, exitance within the solve
tolerance. The machine's load average is printed: on a shared machine the times are
pessimistic; re-run on an idle one.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIZES = {10000: 0.41, 50000: 0.182, 100000: 0.128}  # as benchmarks/scale_bench.py
RUNS = {10000: 3, 50000: 3, 100000: 2}
RESULTS = ROOT / "benchmarks" / "results" / "stages_bench.md"
PATCH_FIELDS = (
    "vertices_m",
    "triangles",
    "triangle_front_patch",
    "triangle_back_patch",
    "triangle_area_m2",
    "centroid_m",
    "normal",
    "area_m2",
    "element",
    "side",
    "patch_triangle_ptr",
    "patch_triangles",
)


def child(patch_size_m: float, runs: int, solve: bool, out: Path) -> None:
    """Time the stages with whichever ``engine`` is first on sys.path; write JSON to out."""
    import numpy as np

    from benchmarks.scale_bench import open_plan_floor
    from engine import pipeline
    from engine.patches import build_patches
    from engine.rooms import office
    from engine.scene import Scene

    def direct_of(scene, patches, layouts):
        settings = scene.settings.resolved()
        _, tau = pipeline.material_arrays(scene, patches)
        _, ds = pipeline._tracers(scene, settings, patches)
        pts, nrm, _ = pipeline.stacked_sensors(layouts)
        ds.tracer.occluded(pts[:1], pts[:1] + 1.0)  # Embree builds its BVH on the first query
        return lambda: pipeline.direct_light(scene, settings, ds, patches, tau, pts, nrm, lambda *a: None)

    small = Scene.model_validate(office(quality="draft"))  # compile and warm up
    direct_of(small, *pipeline.geometry_patches(small, small.settings.resolved()))()

    scene = Scene.model_validate(open_plan_floor(patch_size_m))
    settings = scene.settings.resolved()
    times = {"patches": [], "direct": []}
    for _ in range(runs):
        t = time.perf_counter()
        patches = build_patches(scene, settings.patch_size_m)
        times["patches"].append(time.perf_counter() - t)
    _, layouts = pipeline.geometry_patches(scene, settings)
    run_direct = direct_of(scene, patches, layouts)
    for _ in range(runs):
        t = time.perf_counter()
        direct = run_direct()
        times["direct"].append(time.perf_counter() - t)
    digest = hashlib.sha256()
    for f in PATCH_FIELDS:
        digest.update(np.ascontiguousarray(getattr(patches, f)).tobytes())
    doc = {
        "patches": patches.n_patches,
        "median_s": {k: statistics.median(v) for k, v in times.items()},
        "patch_sha256": digest.hexdigest(),
        "e0_lx": [c.patches_lx.tolist() for c in direct.components],
    }
    if solve:
        from engine.formfactors import hemisphere_form_factors
        from engine.solve import ArrivalOperator, gmres_blocks, jacobi_blocks

        tracer, through = pipeline._tracers(scene, settings, patches)
        ff = hemisphere_form_factors(patches, tracer, settings.rays_per_patch, settings.seed, through=through)
        rho, _ = pipeline.material_arrays(scene, patches)
        op = ArrivalOperator(ff.matrix, patches.area_m2)
        rhs = np.stack([rho * c.patches_lx for c in direct.components if np.any(c.patches_lx)], axis=1)
        solved, solve_times = {}, {"jacobi": [], "gmres": []}
        solvers = [("jacobi", jacobi_blocks), ("gmres", gmres_blocks)]
        for r in range(runs):  # alternating which goes first
            for name, fn in solvers[:: 1 if r % 2 == 0 else -1]:
                t = time.perf_counter()
                res = fn(op, rho, rhs, settings.tolerance, settings.max_iterations)
                solve_times[name].append(time.perf_counter() - t)
                doc[f"products {name}"] = res[0].iterations + (1 if name == "jacobi" else 0)
                solved[name] = np.stack([x.exitance_lm_m2 for x in res], axis=1)
        for name, ts in solve_times.items():
            doc["median_s"][f"solve {name}"] = statistics.median(ts)
        doc["nnz"] = int(ff.matrix.nnz)
        doc["solve_rel_diff"] = float(
            np.linalg.norm(solved["gmres"] - solved["jacobi"]) / np.linalg.norm(solved["jacobi"])
        )
    import resource

    doc["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out.write_text(json.dumps(doc))


def run_child(engine_root: Path, patch_size_m: float, runs: int, solve: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(engine_root), str(ROOT)]))
        cmd = [sys.executable, __file__, "--child", str(patch_size_m), str(runs), str(int(solve)), str(out)]
        subprocess.run(cmd, check=True, env=env, cwd=tmp)
        return json.loads(out.read_text())


def export_engine(ref: str, into: Path) -> Path:
    """``engine/`` of a git ref, unpacked into a directory (the baseline's package)."""
    archive = subprocess.run(
        ["git", "archive", ref, "engine"], cwd=ROOT, check=True, capture_output=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", choices=sorted(SIZES), default=sorted(SIZES))
    ap.add_argument("--runs", type=int, help="runs per stage (default: 3, 2 at 100k)")
    ap.add_argument("--baseline", default="main", help="git ref of the engine to compare with")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        size, runs, solve, out = args.child
        child(float(size), int(runs), bool(int(solve)), Path(out))
        return 0
    import numpy as np

    sys.path.insert(0, str(ROOT))
    from benchmarks.engine_bench import format_table, load_line, machine_info

    info = machine_info()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    base_commit = subprocess.run(
        ["git", "rev-parse", "--short", args.baseline], cwd=ROOT, capture_output=True, text=True
    )
    before = os.getloadavg()
    rows, checks = [], []
    with tempfile.TemporaryDirectory() as tmp:
        base_root = export_engine(args.baseline, Path(tmp))
        for n in args.sizes:
            runs = args.runs or RUNS[n]
            print(f"… {n} patches ({runs} run(s))", file=sys.stderr, flush=True)
            old = run_child(base_root, SIZES[n], runs, False)
            new = run_child(ROOT, SIZES[n], runs, True)
            mo, mn = old["median_s"], new["median_s"]
            rows.append(
                [
                    str(new["patches"]),
                    str(runs),
                    f"{mo['patches']:.2f}",
                    f"{mn['patches']:.2f}",
                    f"{mo['patches'] / mn['patches']:.1f}",
                    f"{mo['direct']:.2f}",
                    f"{mn['direct']:.2f}",
                    f"{mo['direct'] / mn['direct']:.1f}",
                    f"{mn['solve jacobi']:.2f} ({new['products jacobi']})",
                    f"{mn['solve gmres']:.2f} ({new['products gmres']})",
                    f"{mn['solve jacobi'] / mn['solve gmres']:.1f}",
                    f"{new['nnz'] / 1e6:.1f}M",
                    f"{new['peak_rss_mib']:.0f}",
                ]
            )
            e_old = np.array(old["e0_lx"])
            e_new = np.array(new["e0_lx"])
            checks.append(
                f"  {new['patches']} patches: patch arrays "
                f"{'bit for bit the same' if old['patch_sha256'] == new['patch_sha256'] else 'DIFFER'}; "
                f"E₀ max |Δ| / max E₀ = {np.abs(e_new - e_old).max() / np.abs(e_old).max():.1e}; "
                f"exitance GMRES vs Jacobi ‖Δ‖/‖B‖ = {new['solve_rel_diff']:.1e} (tolerance 1e-6 each)"
            )
    after = os.getloadavg()
    head = [
        "patches",
        "runs",
        "patches old [s]",
        "new [s]",
        "×",
        "direct old [s]",
        "new [s]",
        "×",
        "solve Jacobi [s] (K products)",
        "GMRES [s] (K products)",
        "×",
        "nnz F",
        "peak RSS new [MiB]",
    ]
    lines = [
        f"machine: {info['cpu']}; {info['usable_cores']} usable of {info['logical_cores']} logical cores; "
        f"numpy {info['numpy']}, scipy {info['scipy']}, embreex {info['embreex']}",
        f"new: {commit.stdout.strip()} (this checkout); old: {args.baseline} ({base_commit.stdout.strip()})",
        "scene: benchmarks/scale_bench.py's open-plan floor (24 panels in 4 groups, 24 desks), 'standard' rays",
        load_line(before, after),
        "",
        "Medians over 'runs'. Solve: the four groups' block on one operator, to relative residual 1e-6; "
        "Jacobi's products include its final residual product, GMRES needs none (K B kept).",
        format_table(head, rows),
        "",
        "Same numbers",
        *checks,
    ]
    print("\n".join(lines))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("```\n" + "\n".join(lines) + "\n```\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
