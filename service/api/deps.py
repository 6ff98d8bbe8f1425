"""Dependencies as Annotated aliases, so handlers read as plain functions."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from ..core.config import ServiceSettings, hash_key
from ..errors import ProblemException
from ..problems import problem
from ..runtime import Runtime
from ..store import JobStore

DEVELOPMENT_OWNER = "development"

bearer = HTTPBearer(auto_error=False, description="An API key: `Authorization: Bearer <key>`.")


def get_runtime(request: Request) -> Runtime:
    return request.app.state.runtime


RuntimeDep = Annotated[Runtime, Depends(get_runtime)]


def get_settings(runtime: RuntimeDep) -> ServiceSettings:
    return runtime.settings


def get_store(runtime: RuntimeDep) -> JobStore:
    return runtime.store


SettingsDep = Annotated[ServiceSettings, Depends(get_settings)]
StoreDep = Annotated[JobStore, Depends(get_store)]


def unauthorized(detail: str) -> ProblemException:
    return ProblemException(
        problem(401, "unauthorized", "Unauthorized", detail),
        headers={"WWW-Authenticate": 'Bearer realm="heliodon"'},
    )


def match_key(key: str, hashes: frozenset[str]) -> str | None:
    """The stored digest matching ``key``, compared in constant time; None if none does."""
    digest = hash_key(key)
    found = None
    for h in hashes:
        if hmac.compare_digest(h, digest):
            found = h
    return found


def get_owner(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
) -> str:
    """The caller's owner id: the digest of its key (or 'development' without keys)."""
    if credentials is None:
        if settings.development:
            return DEVELOPMENT_OWNER
        raise unauthorized("missing API key: send Authorization: Bearer <key>")
    if settings.development and not settings.api_keys:
        return DEVELOPMENT_OWNER
    owner = match_key(credentials.credentials, settings.api_keys)
    if owner is None:
        raise unauthorized("unknown API key")
    return owner


CurrentOwner = Annotated[str, Depends(get_owner)]
