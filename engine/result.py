"""The result document (``result.json``): every quantity names its unit."""

from __future__ import annotations

import numpy as np

from .patches import PatchSet
from .solve import SolveResult


def summary(values: np.ndarray) -> dict:
    """mean, min, max, median and uniformity (min / mean) of sensor values."""
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return {"mean": None, "min": None, "max": None, "median": None, "uniformity": None}
    mean = float(v.mean())
    return {
        "mean": mean,
        "min": float(v.min()),
        "max": float(v.max()),
        "median": float(np.median(v)),
        "uniformity": float(v.min() / mean) if mean > 0 else None,
    }


def surface_entries(patches: PatchSet, h: np.ndarray, b: np.ndarray) -> list[dict]:
    """Area-weighted means per element and side (a two-sided surface reports both sides)."""
    out = []
    a = patches.area_m2
    for k, e in enumerate(patches.elements):
        for side, label in ((1, "front"), (-1, "back")):
            m = (patches.element == k) & (patches.side == side)
            if not m.any():
                continue
            area = float(a[m].sum())
            exitance = float((a[m] * b[m]).sum() / area)
            out.append(
                {
                    "name": e.name,
                    "side": label,
                    "kind": e.kind,
                    "material": e.material,
                    "area_m2": area,
                    "mean_illuminance_lx": float((a[m] * h[m]).sum() / area),
                    "mean_exitance_lm_m2": exitance,
                    "mean_luminance_cd_m2": exitance / np.pi,
                }
            )
    return out


def result_document(scene, settings, patches, sensors, energy, sol: SolveResult, h, b, counts, times) -> dict:
    sensor_docs = []
    for s in sensors:
        d = {
            "name": s.name,
            "points": s.points_m.tolist(),
            "normals": s.normals.tolist(),
            "illuminance_lx": s.illuminance_lx.tolist(),
            "noise_lx": s.noise_lx.tolist(),
            "summary_lx": summary(s.illuminance_lx),
        }
        if s.daylight_factor_pct is not None:
            d["daylight_factor_pct"] = s.daylight_factor_pct.tolist()
            d["summary_daylight_factor_pct"] = summary(s.daylight_factor_pct)
        sensor_docs.append(d)
    return {
        "heliodon_result_version": 1,
        "scene": scene.name,
        "settings": settings.model_dump(),
        "sensors": sensor_docs,
        "surfaces": surface_entries(patches, h, b),
        "energy": {
            "emitted_lm": energy.emitted_lm,
            "direct_on_surfaces_lm": energy.direct_on_surfaces_lm,
            "absorbed_lm": energy.absorbed_lm,
            "escaped_lm": energy.escaped_lm,
            "absorbed_per_surface_lm": energy.absorbed_per_element_lm,
            "balance_error": energy.balance_error,
        },
        "solver": {"name": sol.solver, "iterations": sol.iterations, "relative_residual": sol.residual},
        "counts": counts,
        "timings_s": {k.removesuffix("_s"): v for k, v in times.items()},
    }
