"""Service settings: one pydantic-settings class, validated at start-up.

Every field can be set by an environment variable prefixed ``HELIODON_`` (e.g.
``HELIODON_DATA_DIR``). API keys come from ``HELIODON_API_KEYS`` (comma-separated; each
key is taken exactly as written between the commas, only surrounding white space removed:
``#`` and every other character are part of the key) and/or a file named by
``HELIODON_API_KEYS_FILE`` (one key a line; a line whose first character is ``#`` is a
comment). They are turned into SHA-256 hex digests while the settings are read, and only
the digests are kept. docs/service.md lists every setting with its default.
"""

from __future__ import annotations

import hashlib
import ipaddress
from pathlib import Path
from typing import Annotated, Literal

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
    """Keys from ``HELIODON_API_KEYS``: comma-separated, each exactly as given (surrounding
    white space removed, blank entries dropped); no comment syntax."""
    return [k.strip() for k in text.split(",") if k.strip()]


def _parse_keys_file(text: str) -> list[str]:
    """Keys from a keys file: one a line (surrounding white space removed); blank lines
    and lines starting with ``#`` are skipped. A ``#`` inside a key is part of it."""
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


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
    max_vertices: int = Field(
        default=100_000, ge=3, description="Most polygon vertices per scene (413 above)."
    )
    max_daylight_pairs: int = Field(
        default=200_000_000,
        ge=1,
        description="Most daylight receiver × opening-cell pairs per scene (413 above).",
    )
    max_pixels: int = Field(
        default=30_000_000,
        ge=1,
        description="Most picture pixels per scene, over every view, style and map (413 above).",
    )
    max_batch_items: int = Field(default=200, ge=1, description="Largest number of scenes per job.")
    worker_memory_bytes: int = Field(
        default=16 * 2**30,
        ge=0,
        description="Address-space cap of each worker process (RLIMIT_AS) [bytes]; a job "
        "that needs more fails alone with a memory-limit problem. 0: no cap.",
    )
    shutdown_grace_s: float = Field(
        default=30.0,
        ge=0,
        description="On SIGTERM, how long running jobs may go on to finish [s]; those still "
        "running then are put back in the queue (never cancelled) and run after a restart.",
    )
    job_retention_s: float = Field(
        default=30 * 86400.0,
        ge=0,
        description="Finished jobs (and their artifacts) older than this are deleted [s]; 0: kept for ever.",
    )
    max_active_jobs_per_key: int = Field(
        default=100,
        ge=1,
        description="Most queued plus running jobs per API key (429 above).",
    )
    cors_origins: Annotated[tuple[str, ...], NoDecode] = Field(
        default=(),
        description="Browser origins allowed by CORS, comma-separated (e.g. "
        "https://app.example.org); none by default (CORS closed).",
    )
    metrics_key: str | None = Field(
        default=None,
        description="Key for GET /metrics (Authorization: Bearer <key>). Unset: /metrics needs "
        "any API key (none in development mode).",
    )
    max_attempts: int = Field(
        default=2,
        ge=1,
        description="Runs of a job interrupted by a service stop before it is failed.",
    )
    executor: Literal["local", "dask"] = Field(
        default="local",
        description="Where jobs run: 'local' (worker processes this service starts) or "
        "'dask' (tasks on the Dask distributed cluster at dask_address; needs heliodon[dask]).",
    )
    dask_address: str | None = Field(
        default=None,
        description="Scheduler address of the Dask cluster (tcp://host:8786); needed when executor=dask.",
    )
    dask_split_patches: int = Field(
        default=20000,
        ge=1,
        description="Scenes estimated at this many patches or more have their hemisphere form "
        "factors built in row blocks on several Dask workers, then assembled.",
    )
    dask_form_factor_blocks: int = Field(
        default=0,
        ge=0,
        le=4096,
        description="Row blocks of such a build; 0: three per Dask worker at submission "
        "(none, one geometry task, on a cluster of one worker).",
    )
    annual_sensor_chunk: int | None = Field(
        default=None,
        ge=1,
        description="Sensors per chunk of an annual run's hourly products and shade operation "
        "(one Dask task each on the dask executor); unset: the engine's default "
        "(engine.annual.split.SENSOR_CHUNK). Both executors use it, so their results are the same.",
    )
    cache_dir: Path | None = Field(
        default=None,
        description="Geometry cache shared by every Dask worker (a directory on shared storage, "
        "like data_dir's artifacts); default <data_dir>/geometry-cache.",
    )
    weather_dir: Path | None = Field(
        default=None,
        description="The weather library: EPW / TMY3 files an annual job may name in its "
        "scene's annual.weather (plain file names); default <data_dir>/weather.",
    )
    max_annual_products: int = Field(
        default=10**12,
        ge=1,
        description="Most multiply-adds of an annual job's hourly product, records × sensor "
        "points × sky patches × window groups (413 above).",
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

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _origins(cls, value: object) -> tuple[str, ...]:
        if value is None:
            return ()
        if isinstance(value, str):
            value = value.split(",")
        return tuple(o.strip() for o in value if str(o).strip())

    @property
    def work_limits(self):
        """The cost limits of a job's scene (service.limits.WorkLimits)."""
        from ..limits import WorkLimits

        return WorkLimits(
            max_vertices=self.max_vertices,
            max_patches=self.max_patches,
            max_rays=self.max_rays,
            max_daylight_pairs=self.max_daylight_pairs,
            max_pixels=self.max_pixels,
            max_annual_products=self.max_annual_products,
        )

    @property
    def weather_library(self) -> Path:
        """The folder of named weather files (weather_dir, or <data_dir>/weather)."""
        return self.weather_dir if self.weather_dir is not None else self.data_dir / "weather"

    @property
    def sync_work_limits(self):
        """The cost limits of POST /v1/simulations (patches capped by max_sync_patches)."""
        from dataclasses import replace

        return replace(self.work_limits, max_patches=min(self.max_sync_patches, self.max_patches))

    @model_validator(mode="after")
    def _keys_file_and_mode(self) -> ServiceSettings:
        if self.api_keys_file is not None:
            try:
                text = self.api_keys_file.read_text(encoding="utf-8")
            except OSError as exc:
                raise ValueError(f"api_keys_file: cannot read {self.api_keys_file}: {exc}") from exc
            hashes = self.api_keys | {hash_key(k) for k in _parse_keys_file(text)}
            object.__setattr__(self, "api_keys", frozenset(hashes))
        if self.development and not is_loopback(self.host):
            raise ValueError(
                f"development mode (no API keys) is refused on {self.host!r}: bind to a loopback "
                "address (127.0.0.1, ::1, localhost) or configure HELIODON_API_KEYS"
            )
        if self.executor == "dask" and not self.dask_address:
            raise ValueError("executor=dask needs HELIODON_DASK_ADDRESS (tcp://host:8786)")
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
    def geometry_cache_dir(self) -> Path:
        """The geometry cache directory the Dask workers share."""
        return self.cache_dir if self.cache_dir is not None else self.data_dir / "geometry-cache"

    @property
    def artifacts_dir(self) -> Path:
        """Directory holding one sub-directory of artifacts per job."""
        return self.data_dir / "artifacts"
