"""Image regression for the render tests.

Reference pictures live in tests/engine/render/reference/. Regenerate them (after a
deliberate change to the pictures, and after looking at them) with

    HELIODON_REGENERATE_IMAGES=1 .venv/bin/python -m pytest tests/engine/render
    .venv/bin/python -m pytest tests/engine/render --regenerate-images

A picture matches its reference when both hold (perceptual thresholds, loose enough for
anti-aliasing and Mesa/freetype rounding, tight enough to catch a changed colour map,
camera, missing wall or label):
- mean absolute difference over all pixels and channels <= MEAN_ABS_MAX (of 255), and
- the fraction of pixels whose largest channel difference exceeds PIXEL_DIFF <= FRACTION_MAX.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REFERENCE_DIR = Path(__file__).parent / "reference"
MEAN_ABS_MAX = 2.0
PIXEL_DIFF = 40
FRACTION_MAX = 0.005


def pytest_addoption(parser):
    parser.addoption(
        "--regenerate-images",
        action="store_true",
        default=False,
        help="overwrite the render tests' reference images with the current output",
    )


def image_difference(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(mean absolute difference [0-255], fraction of pixels differing by > PIXEL_DIFF)."""
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    return float(d.mean()), float((d.max(axis=-1) > PIXEL_DIFF).mean())


@pytest.fixture
def regenerate_images(request) -> bool:
    return bool(request.config.getoption("--regenerate-images")) or (
        os.environ.get("HELIODON_REGENERATE_IMAGES", "") not in ("", "0")
    )


@pytest.fixture
def compare_image(regenerate_images):
    """compare_image(name, png_path): assert the picture matches reference/<name>.png."""

    def check(name: str, png: Path) -> None:
        ref = REFERENCE_DIR / f"{name}.png"
        got = np.asarray(Image.open(png).convert("RGB"))
        if regenerate_images:
            REFERENCE_DIR.mkdir(exist_ok=True)
            Image.fromarray(got).save(ref, optimize=True)
            return
        assert ref.exists(), f"no reference {ref}; run with --regenerate-images"
        want = np.asarray(Image.open(ref).convert("RGB"))
        assert got.shape == want.shape, f"{name}: size {got.shape} != reference {want.shape}"
        mean_abs, fraction = image_difference(got, want)
        assert mean_abs <= MEAN_ABS_MAX and fraction <= FRACTION_MAX, (
            f"{name}: mean |Δ| = {mean_abs:.2f} (max {MEAN_ABS_MAX}), "
            f"{100 * fraction:.2f} % pixels off by > {PIXEL_DIFF} (max {100 * FRACTION_MAX} %); "
            f"picture written to {png}"
        )

    return check


EXAMPLES_DIR = Path(__file__).resolve().parents[3] / "examples"


def solve_example(name: str):
    """examples/<name>.json solved at draft quality (seeded by the example's settings)."""
    import json

    from engine.pipeline import simulate
    from engine.scene import Scene

    doc = json.loads((EXAMPLES_DIR / f"{name}.json").read_text())
    doc.setdefault("settings", {})["quality"] = "draft"
    return simulate(Scene.model_validate(doc))


@pytest.fixture(scope="session")
def office():
    """examples/office.json (ceiling panels, no windows), draft quality."""
    return solve_example("office")


@pytest.fixture(scope="session")
def sidelit():
    """examples/sidelit_office.json (a south window under a CIE overcast sky), draft."""
    return solve_example("sidelit_office")
