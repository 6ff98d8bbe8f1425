"""Daylight benchmark: the sidelit office under the CIE overcast sky (prints one table).

    python benchmarks/daylight_bench.py [--targets 5000 20000] [--seeds 5]

For each target patch count the patch size is calibrated (``settings.patch_size_m``) and
the actual count printed. At the default quality (``standard``; only the patch size
changes) the scene is solved from scratch once per seed (no geometry cache):

- time to a DF grid: the median wall time of ``simulate`` over the seeds;
- DF spread over seeds: per sensor std/mean across seeds (sample std, ddof = 1), the
  max and median over the grid's sensors (target: under 2 % at every sensor);
- for comparison, the engine's own noise estimate (noise_lx / illuminance_lx, max over
  sensors, seed 0).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def patch_size_for(doc: dict, target_patches: int) -> tuple[float, int]:
    """Patch size [m] whose patch count is near ``target_patches``, and that count.

    The count scales roughly as 1/size²; three secant-style corrections on that law.
    """
    from engine.patches import build_patches
    from engine.scene import load_scene

    scene = load_scene(doc)
    size = 0.25
    n = build_patches(scene, size).n_patches
    for _ in range(3):
        size *= np.sqrt(n / target_patches)
        n = build_patches(scene, size).n_patches
    return float(size), int(n)


def seed_runs(doc: dict, patch_size_m: float, seeds: range):
    """DF [%] (s, k) per seed and sensor, wall times [s] (s,), engine noise (k,) of the first seed."""
    from engine.pipeline import simulate
    from engine.scene import load_scene

    dfs, times, noise = [], [], None
    for seed in seeds:
        d = {**doc, "settings": {**doc["settings"], "seed": seed, "patch_size_m": patch_size_m}}
        scene = load_scene(d)
        t = time.perf_counter()
        sol = simulate(scene)
        times.append(time.perf_counter() - t)
        steps = {k: round(v, 2) for k, v in sol.document["timings_s"].items()}
        print(f"  seed {seed}: {times[-1]:.2f} s {steps}", file=sys.stderr, flush=True)
        s = sol.sensors[0]
        dfs.append(np.asarray(s.daylight_factor_pct))
        if noise is None:
            noise = np.asarray(s.noise_lx) / np.asarray(s.illuminance_lx)
    return np.asarray(dfs), np.asarray(times), noise


def seed_spread(dfs: np.ndarray) -> np.ndarray:
    """Per-sensor relative spread std/mean (k,) of DF (s, k) across seeds (ddof = 1)."""
    return dfs.std(axis=0, ddof=1) / dfs.mean(axis=0)


def main() -> int:
    from engine.rooms import sidelit_office

    ap = argparse.ArgumentParser()
    ap.add_argument("--targets", type=int, nargs="+", default=[5000, 20000])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    doc = sidelit_office(quality="standard")
    rows = []
    for target in args.targets:
        size, n = patch_size_for(doc, target)
        dfs, times, noise = seed_runs(doc, size, range(args.seeds))
        spread = seed_spread(dfs)
        rows.append((target, n, size, times, dfs, spread, noise))
        print(f"done {n} patches: median {statistics.median(times):.2f} s", file=sys.stderr, flush=True)

    k = rows[0][4].shape[1]
    print(f"sidelit office, CIE overcast 10 klx, quality standard, {args.seeds} seeds, {k} DF-grid sensors")
    print()
    print(
        "| target | patches | patch size [m] | time to DF grid [s] median (min–max) "
        "| mean DF [%] | seed spread max | seed spread median | engine noise est. max |"
    )
    print(
        "|-------:|--------:|---------------:|:-------------------------------------"
        "|------------:|----------------:|-------------------:|----------------------:|"
    )
    for target, n, size, times, dfs, spread, noise in rows:
        t = f"{statistics.median(times):.2f} ({times.min():.2f}–{times.max():.2f})"
        print(
            f"| {target:>6} | {n:>7} | {size:>14.4f} | {t:<37} | {dfs.mean():>11.3f} "
            f"| {100 * spread.max():>13.2f} % | {100 * np.median(spread):>16.2f} % | {100 * noise.max():>19.2f} % |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
