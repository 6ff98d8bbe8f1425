"""The ``heliodon`` command line: exit codes, one-line errors, outputs."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from engine.rooms import box_surfaces
from service.cli import main

ROOT = Path(__file__).resolve().parents[2]


def heliodon_command() -> list[str]:
    """The installed console script when there is one, else the module."""
    exe = Path(sys.executable).with_name("heliodon")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "service.cli"]


def small_scene(**extra) -> dict:
    return {
        "name": "small",
        "materials": {"wall": {"reflectance": 0.5}},
        "surfaces": box_surfaces(3.0, 3.0, 2.5),
        "luminaires": [{"name": "p", "type": "point", "position": [1.5, 1.5, 2.2], "flux_lm": 1000}],
        "sensors": [{"name": "grid", "type": "grid", "surface": "floor", "spacing_m": 1.0, "inset_m": 0.5}],
        "settings": {"quality": "draft"},
        **extra,
    }


def test_example_runs_from_the_installed_command(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            *heliodon_command(),
            "simulate",
            str(ROOT / "examples" / "office.json"),
            "--out",
            str(out),
            "--no-pictures",
            "--no-cache",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "result.json").read_text())
    wp = next(s for s in doc["sensors"] if s["name"] == "workplane")
    assert len(wp["illuminance_lx"]) == len(wp["points"]) > 50
    # 8 panels × 3600 lm on a 48 m² office: a few hundred lux on the workplane
    assert 300 < wp["summary_lx"]["mean"] < 800
    assert abs(doc["energy"]["balance_error"]) < 0.005
    assert (out / "sensors_workplane.csv").exists()


def test_simulate_writes_result_and_reuses_geometry(tmp_path, capsys):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(small_scene()))
    cache = tmp_path / "cache"
    assert (
        main(
            [
                "simulate",
                str(scene),
                "--out",
                str(tmp_path / "a"),
                "--no-pictures",
                "--cache-dir",
                str(cache),
                "-q",
            ]
        )
        == 0
    )
    first = json.loads((tmp_path / "a" / "result.json").read_text())
    assert not first["counts"]["geometry_reused"]
    # change only a material: the geometry comes from the on-disk cache
    doc = small_scene()
    doc["materials"]["wall"]["reflectance"] = 0.7
    scene.write_text(json.dumps(doc))
    assert (
        main(
            [
                "simulate",
                str(scene),
                "--out",
                str(tmp_path / "b"),
                "--no-pictures",
                "--cache-dir",
                str(cache),
                "-q",
            ]
        )
        == 0
    )
    second = json.loads((tmp_path / "b" / "result.json").read_text())
    assert second["counts"]["geometry_reused"]
    assert second["sensors"][0]["summary_lx"]["mean"] > first["sensors"][0]["summary_lx"]["mean"]


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("{not json", "invalid JSON at line 1"),
        (json.dumps(small_scene(materials={"wall": {"reflectance": 1.5}})), "materials.wall.reflectance"),
        (json.dumps({**small_scene(), "surfaces": []}), "surfaces"),
    ],
)
def test_invalid_input_exits_2_with_one_line(tmp_path, capsys, content, words):
    scene = tmp_path / "bad.json"
    scene.write_text(content)
    assert main(["validate", str(scene)]) == 2
    err = capsys.readouterr().err
    assert words in err
    assert err.count("\n") == 1
    assert main(["simulate", str(scene), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.json")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_validate_accepts_the_examples(capsys):
    for path in sorted((ROOT / "examples").glob("*.json")):
        assert main(["validate", str(path)]) == 0, path
    assert "valid scene" in capsys.readouterr().out


@pytest.mark.skipif(
    shutil.which("heliodon") is None and not Path(sys.executable).with_name("heliodon").exists(),
    reason="console script not installed",
)
def test_console_script_reports_usage():
    proc = subprocess.run([*heliodon_command(), "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert "simulate" in proc.stdout
