"""settings.mesh through the CLI and the service: an adaptive scene runs end to end and
the combinations it does not model are refused naming settings.mesh (exit 2 / 422)."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from service.cli import main
from service.main import create_app
from tests.engine.hierarchical.test_adaptive_pipeline import desk_document
from tests.service.conftest import AUTH_A, REAL, make_settings

PROBLEM = "application/problem+json"


def with_observer(doc):
    return {**doc, "observers": [{"name": "eye", "position": [1, 1, 1.2], "direction": [1, 0, 0]}]}


def test_cli_simulates_an_adaptive_scene_and_draws_its_mesh(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(desk_document(mesh="adaptive")))
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "result.json").read_text())
    assert doc["settings"]["mesh"] == "adaptive"
    assert doc["mesh"]["leaf_elements"] == doc["counts"]["leaf_elements"] > doc["mesh"]["root_elements"]
    assert abs(doc["energy"]["balance_error"]) < 1e-2
    assert (out / "mesh.png").exists() and (out / "mesh.vtp").exists() and (out / "room.glb").exists()


def test_cli_refuses_adaptive_with_an_observer_in_one_line(tmp_path, capsys):
    scene = tmp_path / "bad.json"
    scene.write_text(json.dumps(with_observer(desk_document(mesh="adaptive"))))
    for cmd in (["validate", str(scene)], ["simulate", str(scene), "--out", str(tmp_path / "o")]):
        assert main(cmd) == 2
        err = capsys.readouterr().err
        assert "settings.mesh" in err and "observers" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def real_client(tmp_path_factory):
    settings = make_settings(
        tmp_path_factory.mktemp("adaptive"), simulate=REAL, max_request_bytes=2_000_000, max_sync_patches=5000
    )
    with TestClient(create_app(settings)) as c:
        yield c


def test_service_runs_an_adaptive_scene(real_client):
    r = real_client.post("/v1/simulations", json=desk_document(mesh="adaptive"), headers=AUTH_A)
    assert r.status_code == 200, r.text[:500]
    doc = r.json()
    assert doc["settings"]["mesh"] == "adaptive" and doc["mesh"]["leaf_elements"] > 0


def test_service_bounds_the_adaptive_mesh_by_its_patch_limit(real_client):
    # the sync patch limit (5000) bounds the leaves: a 0.05 tolerance would grow past it
    scene = desk_document(mesh="adaptive", mesh_tolerance=0.05)
    r = real_client.post("/v1/simulations", json=scene, headers=AUTH_A)
    assert r.status_code == 413, r.text[:500]
    assert r.json()["limit"] == "patches" and r.json()["field"] == "settings.mesh_tolerance"


@pytest.mark.parametrize(("path", "prefix"), [("/v1/simulations", ""), ("/v1/jobs", "scene.")])
def test_service_refuses_adaptive_with_an_observer_with_422(real_client, path, prefix):
    scene = with_observer(desk_document(mesh="adaptive"))
    body = scene if path == "/v1/simulations" else {"scene": scene}
    r = real_client.post(path, json=body, headers=AUTH_A)
    assert r.status_code == 422, r.text[:500]
    assert r.headers["content-type"] == PROBLEM
    assert prefix + "settings.mesh" in r.text and "observers" in r.text, r.text
