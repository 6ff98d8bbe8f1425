"""Service settings: one pydantic-settings class, validated at start-up.

Every field can be set by an environment variable prefixed ``HELIODON_`` (e.g.
``HELIODON_DATA_DIR``). API keys come from ``HELIODON_API_KEYS`` (comma-separated) and/or a
file named by ``HELIODON_API_KEYS_FILE`` (one key a line, ``#`` comments); they are turned
into SHA-256 hex digests while the settings are read, and only the digests are kept.
"""

from __future__ import annotations

import hashlib
import ipaddress
from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost"})


def hash_key(key: str) -> str:
    """SHA-256 hex digest of an API key (what the service stores and compares)."""
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def is_loopback(host: str) -> bool:
    """True when ``host`` names only the local machine (127.0.0.0/8, ::1, localhost)."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _parse_keys(text: str) -> list[str]:
    """Keys from a comma- or newline-separated text; blank entries and ``#`` comments dropped."""
    keys = []
    for line in text.replace(",", "\n").splitlines():
        key = line.split("#", 1)[0].strip()
        if key:
            keys.append(key)
    return keys


class ServiceSettings(BaseSettings):
    """Heliodon service settings (environment variables ``HELIODON_<FIELD>``)."""

    model_config = SettingsConfigDict(
        env_prefix="HELIODON_", extra="ignore", frozen=True, hide_input_in_errors=True
    )

    host: str = Field(default="127.0.0.1", description="Address to bind.")
    port: int = Field(default=8000, ge=0, le=65535, description="TCP port.")
    data_dir: Path = Field(
        default=Path("heliodon-data"),
        description="Directory for the SQLite job store and job artifacts.",
    )
    database_url: str | None = Field(
        default=None,
        description="SQLAlchemy URL of the job store; default sqlite:///<data_dir>/jobs.sqlite3. "
        "PostgreSQL: postgresql+psycopg://user:pass@host/db.",
    )
    api_keys: Annotated[frozenset[str], NoDecode] = Field(
        default=frozenset(),
        description="SHA-256 hex digests of the accepted API keys (given as plain keys).",
    )
    api_keys_file: Path | None = Field(default=None, description="File with one API key a line.")
    development: bool = Field(
        default=False,
        description="Accept requests without a key (one shared 'development' owner). "
        "Refused unless bound to a loopback address.",
    )
    job_workers: int = Field(default=2, ge=1, le=256, description="Concurrent batch-job workers.")
    sync_workers: int = Field(default=1, ge=1, le=256, description="Workers for POST /v1/simulations.")
    job_time_limit_s: float = Field(default=3600.0, gt=0, description="Per-job wall time limit [s].")
    sync_time_limit_s: float = Field(default=60.0, gt=0, description="Synchronous time limit [s].")
    max_request_bytes: int = Field(default=20_000_000, ge=1024, description="Largest body [bytes].")
    max_patches: int = Field(default=200_000, ge=1, description="Largest estimated patch count per scene.")
    max_rays: int = Field(default=2_000_000_000, ge=1, description="Largest estimated ray count per scene.")
    max_sync_patches: int = Field(
        default=5_000, ge=1, description="Largest estimated patch count for POST /v1/simulations."
    )
    max_batch_items: int = Field(default=200, ge=1, description="Largest number of scenes per job.")
    max_attempts: int = Field(
        default=2,
        ge=1,
        description="Runs of a job interrupted by a service stop before it is failed.",
    )
    simulate: str = Field(
        default="engine.pipeline:simulate",
        description="'module:function' run in the workers (a seam for tests).",
    )

    @field_validator("api_keys", mode="before")
    @classmethod
    def _hash_keys(cls, value: object) -> frozenset[str]:
        if value is None:
            return frozenset()
        if isinstance(value, str):
            value = _parse_keys(value)
        return frozenset(hash_key(str(k)) for k in value)

    @model_validator(mode="after")
    def _keys_file_and_mode(self) -> ServiceSettings:
        if self.api_keys_file is not None:
            try:
                text = self.api_keys_file.read_text(encoding="utf-8")
            except OSError as exc:
                raise ValueError(f"api_keys_file: cannot read {self.api_keys_file}: {exc}") from exc
            hashes = self.api_keys | {hash_key(k) for k in _parse_keys(text)}
            object.__setattr__(self, "api_keys", frozenset(hashes))
        if self.development and not is_loopback(self.host):
            raise ValueError(
                f"development mode (no API keys) is refused on {self.host!r}: bind to a loopback "
                "address (127.0.0.1, ::1, localhost) or configure HELIODON_API_KEYS"
            )
        if not self.development and not self.api_keys:
            raise ValueError(
                "no API keys: set HELIODON_API_KEYS or HELIODON_API_KEYS_FILE, or "
                "HELIODON_DEVELOPMENT=true on a loopback address"
            )
        return self

    @property
    def resolved_database_url(self) -> str:
        """The job store URL, defaulting to a SQLite file under ``data_dir``."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'jobs.sqlite3').resolve()}"

    @property
    def artifacts_dir(self) -> Path:
        """Directory holding one sub-directory of artifacts per job."""
        return self.data_dir / "artifacts"
