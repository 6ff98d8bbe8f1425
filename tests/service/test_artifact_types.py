"""Media types of the job artifacts the engine writes (service.artifacts.media_type)."""

from pathlib import Path

import pytest

from service.artifacts import media_type


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        # IANA registrations: image/png (RFC 2083), model/gltf-binary (Khronos glTF 2.0),
        # text/csv (RFC 4180), application/json (RFC 8259); .vtp has none, VTK's XML
        # PolyData gets a vendor type
        ("view-plan-natural.png", "image/png"),
        ("room.glb", "model/gltf-binary"),
        ("room.vtp", "application/vnd.vtk.vtp+xml"),
        ("sensors_workplane.csv", "text/csv"),
        ("result.json", "application/json"),
        ("north/ROOM.GLB", "model/gltf-binary"),
    ],
)
def test_artifact_media_types(name, expected):
    assert media_type(Path(name)) == expected


def test_unknown_suffix_is_octet_stream():
    assert media_type(Path("blob.heliodon-unknown")) == "application/octet-stream"
