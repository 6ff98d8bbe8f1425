"""Response documentation shared by the routes."""

from __future__ import annotations

from ...schemas import Problem

_DESCRIPTIONS = {
    400: "The body cannot be read (not UTF-8 text)",
    401: "Missing or unknown API key",
    404: "No such job for this key",
    409: "The job is not in a state that allows this",
    413: "Request body or estimated work over a limit",
    422: "Invalid request; `errors` names each field by JSON pointer",
    503: "Busy or not ready",
    504: "Time limit exceeded",
}


def problem_responses(*statuses: int) -> dict[int, dict]:
    """OpenAPI responses with a problem+json body for each status."""
    return {s: {"model": Problem, "description": _DESCRIPTIONS[s]} for s in statuses}
