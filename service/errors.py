"""FastAPI exception handlers: every error leaves as problem+json (RFC 9457).

Routes and the engine raise; the handlers registered here answer. Unexpected exceptions
become a bare 500 problem; the traceback goes to the server log, never to the client.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from engine.errors import HeliodonError

from .problems import internal_problem, problem, problem_for_engine_error, validation_problem

log = logging.getLogger("heliodon.service")

PROBLEM_MEDIA_TYPE = "application/problem+json"


class ProblemException(Exception):
    """Raised by service code to answer with a ready problem document."""

    def __init__(self, problem: dict[str, Any], headers: dict[str, str] | None = None):
        self.problem = problem
        self.headers = headers or {}
        super().__init__(problem.get("detail") or problem.get("title"))


def problem_response(doc: dict, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(doc, status_code=doc["status"], media_type=PROBLEM_MEDIA_TYPE, headers=headers)


async def _on_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    return problem_response(validation_problem(list(exc.errors()), exc.body))


async def _on_problem(request: Request, exc: ProblemException) -> JSONResponse:
    return problem_response(exc.problem, exc.headers)


async def _on_engine(request: Request, exc: HeliodonError) -> JSONResponse:
    return problem_response(problem_for_engine_error(exc))


_HTTP_SLUGS = {401: "unauthorized", 404: "not-found", 405: "method-not-allowed", 413: "too-large"}


async def _on_http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    slug = _HTTP_SLUGS.get(exc.status_code, f"http-{exc.status_code}")
    title = str(exc.detail) if exc.detail else "HTTP error"
    doc = problem(exc.status_code, slug, title, str(exc.detail) if exc.detail else None)
    return problem_response(doc, getattr(exc, "headers", None))


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path)
    return problem_response(internal_problem())


def install_handlers(app: FastAPI) -> None:
    """Register every exception handler on ``app``."""
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(ProblemException, _on_problem)
    app.add_exception_handler(HeliodonError, _on_engine)
    app.add_exception_handler(StarletteHTTPException, _on_http)
    app.add_exception_handler(Exception, _on_unexpected)
