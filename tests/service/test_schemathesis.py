"""Schemathesis against the running service, over the checked-in OpenAPI document.

The property-based run itself lives in ``api_conformance.py`` and runs here in a fresh
interpreter: in a long session (the whole suite in one process, after the render tests
and the other service tests) schemathesis 4.32 sometimes fails to *generate* a
POST /v1/jobs body ("Cannot generate an array with 1 demanded elements", raised by its
own strategy builder before any request is sent); in a fresh process the same
derandomized run generates and passes every time. The checks are the same either way:
no 5xx, every response conforms to the schema.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_api_conforms_to_its_openapi_document():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:xdist",
            "-p",
            "no:cacheprovider",
            "tests/service/api_conformance.py",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout
