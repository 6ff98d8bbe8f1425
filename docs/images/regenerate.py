"""Regenerate the README's pictures from the example rooms (standard quality, 1200 × 800).

.venv/bin/python docs/images/regenerate.py
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from engine.pipeline import simulate
from engine.render import render_solution
from engine.scene import Scene

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
PICKS = {
    # (example, file written by render_solution) -> name in docs/images
    ("sidelit_office", "view-interior-natural.png"): "sidelit-interior-natural.png",
    ("sidelit_office", "view-interior-false-color.png"): "sidelit-interior-false-colour.png",
    ("office", "view-axonometric-natural.png"): "office-axonometric-natural.png",
    ("sidelit_office", "view-plan-false-color.png"): "sidelit-plan-false-colour.png",
    ("office", "map-workplane.png"): "office-illuminance-map.png",
    ("sidelit_office", "map-df-grid.png"): "sidelit-daylight-factor-map.png",
}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for example in sorted({e for e, _ in PICKS}):
            scene = Scene.model_validate(json.loads((ROOT / "examples" / f"{example}.json").read_text()))
            render_solution(simulate(scene), Path(tmp) / example, size_px=(1200, 800))
        for (example, name), target in PICKS.items():
            shutil.copyfile(Path(tmp) / example / name, HERE / target)
            print(HERE / target)


if __name__ == "__main__":
    main()
