"""Run by tests/service/test_schemathesis.py in a fresh interpreter.

Schemathesis over the checked-in OpenAPI document against the running service (real
engine): no 5xx, every status, media type, header and body as documented."""

from __future__ import annotations

from pathlib import Path

import pytest

schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.specs.openapi.checks import (  # noqa: E402
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from tests.service.conftest import AUTH_A, HAVE_PIPELINE, KEY_A, REAL  # noqa: E402
from tests.service.test_restart import free_port, start_service  # noqa: E402

pytestmark = pytest.mark.skipif(
    not HAVE_PIPELINE, reason="engine.pipeline (the lead's engine issue) is not on main yet"
)

ROOT = Path(__file__).resolve().parents[2]
schema = schemathesis.openapi.from_path(str(ROOT / "openapi" / "openapi.json"))
schema.config.phases.update(phases=["examples", "fuzzing"])  # bounded: max_examples each
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
]


@pytest.fixture(scope="module")
def base_url(tmp_path_factory):
    port = free_port()
    # Small limits keep generated scenes cheap: bigger ones are answered 413 or 504.
    env = {
        "HELIODON_SYNC_TIME_LIMIT_S": "3",
        "HELIODON_MAX_SYNC_PATCHES": "400",
        "HELIODON_MAX_RAYS": "1000000",
        "HELIODON_JOB_TIME_LIMIT_S": "5",
    }
    proc = start_service(tmp_path_factory.mktemp("st"), REAL, port, extra_env=env)
    yield f"http://127.0.0.1:{port}"
    proc.terminate()
    proc.wait(20)


@schema.parametrize()
@settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
def test_api_conforms(case, base_url):
    assert KEY_A
    case.call_and_validate(base_url=base_url, headers=AUTH_A, checks=CHECKS, timeout=30)
