"""A throwaway PostgreSQL cluster for the job-store tests.

``scripts/setup.sh test`` installs Debian's server binaries (no cluster of its own). The
session fixture ``pg_cluster`` runs ``initdb`` and ``pg_ctl`` from
``/usr/lib/postgresql/<newest>/bin`` in a fresh temporary directory, listening on a free
TCP port of 127.0.0.1 only, with a random password. As root it runs them as the
``postgres`` system user (the server refuses to run as root). It is stopped and its
directory removed at the end of the session. Without the binaries or the driver the
PostgreSQL tests are skipped, saying why (on a developer's machine), or fail (under CI=true).
"""

from __future__ import annotations

import glob
import importlib.util
import os
import pwd
import secrets
import shutil
import socket
import subprocess
import tempfile
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

PG_BIN_GLOB = "/usr/lib/postgresql/*/bin"
SERVICE_USER = "postgres"


def find_pg_bin() -> Path | None:
    """The newest ``/usr/lib/postgresql/<major>/bin`` holding initdb, pg_ctl and postgres."""
    found = [
        Path(d)
        for d in glob.glob(PG_BIN_GLOB)
        if all((Path(d) / exe).is_file() for exe in ("initdb", "pg_ctl", "postgres"))
    ]
    return max(found, key=lambda d: int(d.parent.name), default=None) if found else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _as_user(argv: list[str]) -> list[str]:
    """``argv`` run as the ``postgres`` user when we are root, else as ourselves."""
    return ["runuser", "-u", SERVICE_USER, "--", *argv] if os.geteuid() == 0 else argv


@dataclass(frozen=True)
class PgCluster:
    """A running throwaway cluster; ``url(db)`` is an SQLAlchemy URL for one database."""

    bin_dir: Path
    root: Path
    port: int
    user: str
    password: str

    def url(self, database: str) -> str:
        return f"postgresql+psycopg://{self.user}:{self.password}@127.0.0.1:{self.port}/{database}"

    def _admin(self, sql: str) -> None:
        from sqlalchemy import create_engine, text

        engine = create_engine(self.url("postgres"), isolation_level="AUTOCOMMIT")
        try:
            with engine.connect() as conn:
                conn.execute(text(sql))
        finally:
            engine.dispose()

    @contextmanager
    def database(self) -> Iterator[str]:
        """A new empty database for one test (or module); dropped afterwards."""
        name = f"t_{uuid.uuid4().hex[:12]}"
        self._admin(f'CREATE DATABASE "{name}"')
        try:
            yield self.url(name)
        finally:
            self._admin(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def _skip_reason(bin_dir: Path | None) -> str | None:
    if bin_dir is None:
        return f"no PostgreSQL server binaries under {PG_BIN_GLOB} (bash scripts/setup.sh test installs them)"
    if importlib.util.find_spec("psycopg") is None:
        return "the psycopg driver is not installed (pip install -e '.[test]')"
    if os.geteuid() == 0:
        try:
            pwd.getpwnam(SERVICE_USER)
        except KeyError:
            return f"running as root and there is no {SERVICE_USER!r} user to run the server as"
    return None


def start_cluster(bin_dir: Path) -> PgCluster:
    """initdb + pg_ctl start in a new temporary directory; raises if the server does not start."""
    root = Path(tempfile.mkdtemp(prefix="heliodon-pg-"))  # not under pytest's 0700 tmp dirs
    if os.geteuid() == 0:
        entry = pwd.getpwnam(SERVICE_USER)
        os.chown(root, entry.pw_uid, entry.pw_gid)
    cluster = PgCluster(bin_dir, root, _free_port(), "heliodon", secrets.token_hex(16))
    pwfile = root / "pwfile"
    pwfile.write_text(cluster.password + "\n")
    if os.geteuid() == 0:
        os.chown(pwfile, entry.pw_uid, entry.pw_gid)
    data, log = str(root / "data"), str(root / "log")
    run = dict(check=True, capture_output=True, text=True, timeout=120)
    initdb = [str(bin_dir / "initdb"), "-D", data, "-U", cluster.user, f"--pwfile={pwfile}"]
    subprocess.run(
        _as_user([*initdb, "--auth=scram-sha-256", "--encoding=UTF8", "--locale=C", "--no-sync"]), **run
    )
    # -F: no fsync (a throwaway); the unix socket stays inside the temporary directory. The
    # session time zone is deliberately not UTC (+05:45), as on a server set to local time:
    # timestamptz values then come back with that offset, and the service must still say UTC.
    options = f"-h 127.0.0.1 -p {cluster.port} -k {root} -F -c timezone=Asia/Kathmandu"
    pg_ctl = [str(bin_dir / "pg_ctl"), "-D", data, "-l", log, "-o", options, "-w", "-t", "60"]
    try:
        subprocess.run(_as_user([*pg_ctl, "start"]), **run)
    except subprocess.CalledProcessError as exc:
        text = Path(log).read_text() if Path(log).exists() else ""
        shutil.rmtree(root, ignore_errors=True)
        raise RuntimeError(f"PostgreSQL did not start: {exc.stderr}\n{text}") from exc
    return cluster


def stop_cluster(cluster: PgCluster) -> None:
    pg_ctl = [str(cluster.bin_dir / "pg_ctl"), "-D", str(cluster.root / "data")]
    subprocess.run(_as_user([*pg_ctl, "-m", "immediate", "-w", "stop"]), capture_output=True, timeout=60)
    shutil.rmtree(cluster.root, ignore_errors=True)


@pytest.fixture(scope="session")
def pg_cluster() -> Iterator[PgCluster]:
    bin_dir = find_pg_bin()
    reason = _skip_reason(bin_dir)
    if reason is not None and os.environ.get("CI"):
        pytest.fail(f"CI must test the PostgreSQL job store: {reason}")
    if reason is not None:
        pytest.skip(reason)
    cluster = start_cluster(bin_dir)
    try:
        yield cluster
    finally:
        stop_cluster(cluster)
